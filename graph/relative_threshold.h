// The transition threshold a user gives (BuildParams::threshold, `mograph build
// --threshold`, POST /v1/graphs params.threshold) is relative: RMS aligned point
// distance over the window divided by the body length (bl, core/body_analysis.h:
// the standing height read from the frames). Typical values are 0.02-0.1 (the
// automatic one on cmu/ resolves to about 0.04-0.06). A value over
// kMaxRelativeThreshold (half a body length of RMS distance between whole
// windows of poses) takes nearly any pair of frames as a transition: it is almost
// surely a threshold meant in file units or a percentage, so it is refused with a
// message that says so, before any clip is read.
#pragma once

#include <string_view>

#include "core/result.h"

namespace mg::graph {

inline constexpr double kMaxRelativeThreshold = 0.5;  // bl

// kInvalidArgument unless value is finite and in (0, kMaxRelativeThreshold]:
// "<field>: 4 is relative to the body length (bl): 4 bl of RMS distance takes
// almost any two poses as a transition; expected (0, 0.5], typically 0.02-0.1, or
// auto (to give it in file units, divide by the body length mograph info prints)".
Status CheckRelativeThreshold(double value, std::string_view field);

}  // namespace mg::graph
