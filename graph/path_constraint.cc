#include "graph/path_constraint.h"

#include <algorithm>

#include "core/format.h"

namespace mg::graph {
ConstraintError CheckPathConstraint(const PathDeviation& pd, double body_length, const std::string& prefix) {
  const double bl = body_length > 0 ? body_length : 1.0;
  const double tol = kPathEndToleranceBl * bl;
  const double left = std::max(0.0, 1 - pd.progress) * pd.path_length;
  ConstraintError ce;
  ce.kind = ConstraintKind::kPath;
  ce.error = 1 - pd.progress;
  ce.satisfied = pd.final_distance <= tol && left <= tol;
  ce.detail = prefix + "progress " + core::Fixed(pd.progress, 3) + " (" + core::Fixed(left, 2) + " units of the path left), mean deviation " +
              core::Fixed(pd.mean / bl, 3) + " bl, final distance " + core::Fixed(pd.final_distance, 2) + " units (" +
              core::Fixed(pd.final_distance / bl, 2) + " bl; tolerance " + core::Fixed(kPathEndToleranceBl, 2) + " bl = " +
              core::Fixed(tol, 2) + " units for both)";
  return ce;
}

std::optional<std::string> PathStopsShortWarning(const ConstraintError& path, const PathDeviation& pd,
                                                 double body_length, const std::string& reason) {
  if (path.satisfied) return std::nullopt;
  const double bl = body_length > 0 ? body_length : 1.0;
  std::string w = "path: the walk stops short: progress " + core::Fixed(pd.progress, 3) + ", it ends " +
                  core::Fixed(pd.final_distance, 2) + " units (" + core::Fixed(pd.final_distance / bl, 2) +
                  " bl) from the path's end (tolerance " + core::Fixed(kPathEndToleranceBl, 2) + " bl)";
  if (!reason.empty()) w += "; " + reason;
  return w;
}

}  // namespace mg::graph
