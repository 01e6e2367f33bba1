#include "graph/path_constraint.h"

#include <algorithm>
#include <cstdio>

namespace mg::graph {
namespace {

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace

ConstraintError CheckPathConstraint(const PathDeviation& pd, double body_length, const std::string& prefix) {
  const double bl = body_length > 0 ? body_length : 1.0;
  const double tol = kPathEndToleranceBl * bl;
  const double left = std::max(0.0, 1 - pd.progress) * pd.path_length;
  ConstraintError ce;
  ce.kind = ConstraintKind::kPath;
  ce.error = 1 - pd.progress;
  ce.satisfied = pd.final_distance <= tol && left <= tol;
  ce.detail = prefix + "progress " + Fixed(pd.progress, 3) + " (" + Fixed(left, 2) + " units of the path left), mean deviation " +
              Fixed(pd.mean / bl, 3) + " bl, final distance " + Fixed(pd.final_distance, 2) + " units (" +
              Fixed(pd.final_distance / bl, 2) + " bl; tolerance " + Fixed(kPathEndToleranceBl, 2) + " bl = " +
              Fixed(tol, 2) + " units for both)";
  return ce;
}

std::optional<std::string> PathStopsShortWarning(const ConstraintError& path, const PathDeviation& pd,
                                                 double body_length, const std::string& reason) {
  if (path.satisfied) return std::nullopt;
  const double bl = body_length > 0 ? body_length : 1.0;
  std::string w = "path: the walk stops short: progress " + Fixed(pd.progress, 3) + ", it ends " +
                  Fixed(pd.final_distance, 2) + " units (" + Fixed(pd.final_distance / bl, 2) +
                  " bl) from the path's end (tolerance " + Fixed(kPathEndToleranceBl, 2) + " bl)";
  if (!reason.empty()) w += "; " + reason;
  return w;
}

}  // namespace mg::graph
