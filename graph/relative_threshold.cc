#include "graph/relative_threshold.h"

#include <cmath>
#include <string>

#include "core/format.h"

namespace mg::graph {

Status CheckRelativeThreshold(double value, std::string_view field) {
  const std::string v = core::General(value);
  if (!std::isfinite(value) || value <= 0)
    return MakeError(ErrorCode::kInvalidArgument,
                     std::string(field) + ": expected a finite value > 0 (relative RMS distance, bl), got " + v);
  if (value > kMaxRelativeThreshold)
    return MakeError(ErrorCode::kInvalidArgument,
                     std::string(field) + ": " + v + " is relative to the body length (bl): " + v +
                         " bl of RMS distance takes almost any two poses as a transition; expected (0, 0.5], "
                         "typically 0.02-0.1, or auto (to give it in file units, divide by the body length that "
                         "mograph info prints)");
  return Status::Ok();
}

}  // namespace mg::graph
