// RenderWalkDetailed (walk_renderer.h) in its three steps, for the synthesis stages
// (synthesis_stages.h), which fit the path between the first and the last:
//   RenderStitched         the walk's frames placed and blended at the graph's frame
//                          rate; options' corrections, foot_cleanup and fps are not
//                          applied (the same checks and errors as RenderWalkDetailed);
//   ApplyFloorCorrections  frame f moved rigidly by corrections[f] (world -> world;
//                          frames past its end left alone);
//   FinishRender           foot-skate cleanup (options.foot_cleanup: contacts and
//                          cleanup filled), the time warp to options.fps, the name
//                          "synthesized".
// RenderWalkDetailed = RenderStitched, ApplyFloorCorrections(*options.corrections),
// FinishRender.
#pragma once

#include <vector>

#include "core/motion.h"
#include "core/result.h"
#include "graph/walk_renderer.h"

namespace mg::graph {

Result<RenderedWalk> RenderStitched(const MotionGraph& graph, const Walk& walk, const RenderOptions& options);
Status ApplyFloorCorrections(const std::vector<core::FloorTransform>& corrections, core::Motion* motion);
Status FinishRender(const MotionGraph& graph, const RenderOptions& options, RenderedWalk* rendered);

}  // namespace mg::graph
