// Rendering a graph walk into a clip: the walk's edges' frames concatenated,
// placed in the world, blended across transitions, foot skate cleaned, and
// time-warped to the requested frame rate.
//
// Placement. The renderer carries the same floor transform W (clip -> world) as
// WalkFloorSamples (walk.h): W = walk.start, and after each transition edge
// W := Compose(W, transition.align). Every source pose is moved rigidly with
// core::ApplyFloorTransform (via the carrier joint, so a static ROOT above a
// moving hips works like a moving ROOT).
//
// Clip edge, frames [begin, end) of clip c: pose c(f) moved by W.
// Transition edge A_i -> B_j with blend window k = Transition::window (transition.h;
// the graph's window_frames, or longer for a costlier transition): blended frame p (0..k-1)
// mixes a = A_{i+p} (placed by W) and b = B_{j-k+1+p} (placed by W o align) with
// Kovar's weight alpha = KovarAlpha(p, k) on a:
//   1. each pose is expressed in its own floor frame: the travel joint
//      (MotionDatabase::travel) moved to the floor origin, heading 0;
//   2. the two are interpolated with core::InterpolatePose at t = 1 - alpha
//      (translations lerped, every joint rotation slerped); the travel joint
//      itself, when it has position channels below other joints (a static ROOT),
//      is interpolated in world terms (position lerped, orientation slerped)
//      so the result does not depend on the channel layout above it;
//   3. the blend is placed on the floor where the graph's transition samples say
//      (position lerped, heading interpolated on the short arc: Edge samples),
//      by one more rigid floor transform that maps the blend's own travel-joint
//      floor position and heading exactly onto that sample.
// Hence, before foot cleanup and at the graph's frame rate, the output's
// travel-joint floor trajectory (core::ComputeFloorTrajectory with the
// database's TravelFrame) equals WalkFloorSamples(graph, walk) to rounding, for
// any channel layout. alpha(k-1) = 0, so the last blended frame is exactly b and
// playback continues in B with no seam.
//
// Output: the database skeleton (same SkeletonPtr, same channel layout), frame
// time = the graph's, or 1 / options.fps through core::Resample (done after foot
// cleanup). Name "synthesized".
#pragma once

#include <atomic>
#include <vector>

#include "core/motion.h"
#include "core/result.h"
#include "graph/foot_cleanup.h"
#include "graph/motion_graph.h"
#include "graph/walk.h"

namespace mg::graph {

// Transition edges: Kovar's blend (above), or inertialization (core/inertialization.h):
// the window plays B's frames placed by W o align, and the difference between A's
// frame and B's at the window's first frame (poses and velocities) decays as an
// offset with half-life RenderOptions::halflife_s. The floor trajectory then
// follows B's samples plus the decaying offset instead of the blended samples.
enum class TransitionStyle { kBlend, kInertialize };

struct RenderOptions {
  TransitionStyle transitions = TransitionStyle::kBlend;
  double halflife_s = 0.1;    // kInertialize: the offsets' half-life, seconds
  double fps = 0;             // output frame rate; 0 = the graph's frame rate
  bool foot_cleanup = true;   // hold planted feet with limb IK (foot_cleanup.h)
  int max_frames = -1;        // cut after this many graph-rate frames; -1 = all
  FootCleanupOptions cleanup; // used when foot_cleanup is on
  // Polled between edges and stages: kCancelled when it becomes true (a request's
  // deadline or the server's shutdown; may be null).
  const std::atomic<bool>* cancel = nullptr;
  // Per graph-rate output frame, a rigid floor correction (world -> world)
  // applied to the placed pose before foot cleanup (path fitting,
  // path_fitting.h); frames past its end are left alone. Null: none.
  const std::vector<core::FloorTransform>* corrections = nullptr;
};

// Where one graph-rate output frame comes from: frame frame_a of clip clip_a,
// blended (transition window) with frame frame_b of clip clip_b at weight
// weight_b (0 on clip edges, where clip_b = -1).
struct FrameOrigin {
  int clip_a = 0, frame_a = 0;
  int clip_b = -1, frame_b = -1;
  double weight_b = 0;
};

struct RenderedWalk {
  core::Motion motion;                  // the output (at the output frame rate)
  std::vector<FrameOrigin> origins;     // per graph-rate frame, before resampling
  // Contact labels carried from the source clips (per graph-rate frame, each
  // source clip labelled once by core::DetectContacts): on a blended frame the
  // label of the side with the larger weight (B from weight_b >= 0.5 on). Carried
  // rather than detected on the output, because a skating output foot moves too
  // fast to be detected as planted. Empty when foot cleanup is off.
  // Feet: core::DetectFootJoints of the skeleton (cleanup is skipped without legs).
  core::FootContacts contacts;
  FootCleanupReport cleanup;            // zero when foot cleanup is off
};

// Errors: an invalid walk (ValidateWalk's message), options out of range
// (fps < 0 or not finite, max_frames < -1) as kInvalidArgument, a skeleton with
// no position channels (kFailedPrecondition), resampling failures.
Result<RenderedWalk> RenderWalkDetailed(const MotionGraph& graph, const Walk& walk, const RenderOptions& options);
Result<core::Motion> RenderWalk(const MotionGraph& graph, const Walk& walk, const RenderOptions& options);

}  // namespace mg::graph
