// Quality metrics of a motion (a synthesized clip or a source clip), the figures
// docs/quality.md reports: how well a clip follows a floor path, how much its
// feet skate, and whether it pops (joint acceleration spikes, floor jumps).
//
// Frames and units: world = the clip's frame (file units, Y up, floor = XZ).
// Speeds in file units per second, accelerations in file units per second^2,
// both from the clip's own frame time. "Body lengths" divide by
// Skeleton::CharacteristicLength(). Metrics pooled over several clips compare
// like with like only when the clips share a frame rate (finite differences
// grow with the rate): compare an output with the graph database's clips, which
// are at the graph's working rate.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/motion.h"
#include "core/travel.h"

namespace mg::graph {

// ---- Path following -------------------------------------------------------

// How a floor trajectory follows a floor polyline.
//
// Definitions. The polyline P(s) is parameterised by arc length s in [0, L].
// Each frame's floor position x_f is matched to a point P(s_f) with the matching
// monotone along the path: s_f = argmin over s in piece j_f of |x_f - P(s)|, the
// polyline cut into pieces of length h = L / M (about 0.05 body lengths; fewer
// pieces for very long inputs, at most 8e6 frame x piece cells), and the
// non-decreasing piece sequence j_0 <= j_1 <= ... chosen by dynamic programming
// to minimise the summed distance. Monotone matching is what "follows the path"
// means: a walk that cuts a sharp corner is matched to the leg it is on, even
// where the path turns back towards where it came from (a plain nearest point
// would stay on the first leg), and a closed path (a circle) ends at full
// progress, not at its start. Within a piece s may step back, by < h.
// deviation_f = |x_f - P(s_f)|.
//   mean / max        : mean and largest deviation_f, file units
//   progress          : s_last / L (0..1), how far along the path the clip ends
//   final_distance    : |x_last - P(L)|, file units
// Kovar et al.'s arc-length error (the search objective) is also given:
// arc_error_f = |x_f - P(min(a_f, L))| where a_f is the clip's own travelled
// floor distance up to frame f, measured from x_0.
struct PathDeviation {
  double mean = 0, max = 0;              // file units
  double mean_bl = 0, max_bl = 0;        // body lengths
  double arc_mean = 0, arc_max = 0;      // Kovar's arc-length error, file units
  double arc_sum_sq = 0;                 // sum over frames of its square, file units^2 (the search objective's path term)
  double progress = 0;                   // 0..1
  double final_distance = 0;             // file units
  double path_length = 0;                // L, file units
  int frames = 0;
};

// `positions`: per frame (x, z); `path`: >= 2 points (x, z), file units.
// body_length > 0 (file units). Fewer than 2 path points or no positions give
// a zero PathDeviation with frames = number of positions.
PathDeviation MeasurePathDeviation(const std::vector<Eigen::Vector2d>& positions,
                                   const std::vector<Eigen::Vector2d>& path, double body_length);

// ---- Foot skate -----------------------------------------------------------

// Horizontal (XZ) speed of planted feet. Feet: core::DetectFootJoints; a foot's
// contact points are its joints (ankle .. toe) and the toe End Site when it has
// one. On each frame where core::DetectContacts says a foot is in contact, the
// speed of its lowest point (smallest height above that point's own floor, the
// 5% height quantile over the clip, as DetectContacts judges heights) is the
// central difference |x_{f+1} - x_{f-1}| / (2 dt) (one-sided at the clip ends),
// file units per second. Pooled over both feet, frames and clips.
// Caveat: DetectContacts only calls a foot planted when it is slow (below 15%
// of the body length per second, with hysteresis), so a foot that skates faster
// than that is not counted at all: compare means, and read contact_share too.
struct FootSkate {
  double mean = 0;          // units/s
  double p95 = 0;           // 95th percentile, units/s
  double max = 0;           // units/s
  long long samples = 0;    // (foot, frame) pairs in contact
  double contact_share = 0; // samples / (feet x frames)
};

// All clips must share one skeleton layout (the first clip's foot joints are
// used for all). Clips with fewer than 2 frames are skipped.
FootSkate MeasureFootSkate(const std::vector<const core::Motion*>& clips);
FootSkate MeasureFootSkate(const core::Motion& motion);

// ---- Pops -----------------------------------------------------------------

// Joint acceleration magnitude |p_{f+1} - 2 p_f + p_{f-1}| / dt^2 of every
// joint's global position at every interior frame, pooled over clips.
struct Acceleration {
  double max = 0;           // units/s^2
  double p999 = 0;          // 99.9th percentile, units/s^2
  int max_clip = -1, max_frame = -1, max_joint = -1;  // where max occurs (index into the clip list)
  long long samples = 0;
};
Acceleration MeasureJointAcceleration(const std::vector<const core::Motion*>& clips);
Acceleration MeasureJointAcceleration(const core::Motion& motion);
// The acceleration of joint sample i (frame i / nj, not the first or the last) of world
// positions `pos` (frame-major, nj per frame), units/s^2 with inv_dt2 = 1 / dt^2:
// |p_{f+1} - 2 p_f + p_{f-1}| / dt^2. Every acceleration figure and guard (this file,
// foot_cleanup.cc, path_fitting.cc) computes it so.
inline double JointAccelerationAt(const std::vector<Eigen::Vector3d>& pos, size_t i, int nj, double inv_dt2) {
  return (pos[i + nj] - 2 * pos[i] + pos[i - nj]).norm() * inv_dt2;
}
// The same maximum alone (no percentile) of world positions `pos` (frame-major,
// num_joints per frame, frame time dt seconds), units/s^2; 0 under 3 frames.
double LargestJointAcceleration(const std::vector<Eigen::Vector3d>& pos, int num_joints, double dt);

// The largest joint acceleration a stage that edits a motion (path fitting, foot
// cleanup: their acceleration guards) may leave, units/s^2: the motion's own `peak`
// raised by at most `slack` (relative, >= 0), but not past `cap` (the sources'
// largest; <= 0: no cap) unless the peak already is:
// max(peak, min(peak (1 + slack), cap)) (1 + kAccelerationTie). The last factor keeps
// a tie from being decided by rounding: a frame played as it is accelerates as in its
// source, to rounding that depends on where the walk is (a guard that fired on it in
// one place and not in another would break the walks' invariance under rigid moves).
constexpr double kAccelerationTie = 1e-6;
double AllowedAcceleration(double peak, double slack, double cap);

// Largest frame-to-frame floor displacement |x_{f+1} - x_f| of the travel
// joint (core::ComputeFloorTrajectory with `travel`), file units, over clips.
struct FloorJump {
  double max = 0;            // file units
  int max_clip = -1, max_frame = -1;  // step from max_frame to max_frame + 1
};
FloorJump MeasureFloorJump(const std::vector<const core::Motion*>& clips, const core::TravelFrame& travel);

// ---- Everything at once ---------------------------------------------------

struct MotionQuality {
  PathDeviation path;       // zero when no path is given
  FootSkate skate;
  Acceleration acceleration;
  FloorJump floor_jump;
  double body_length = 0;   // Skeleton::CharacteristicLength, file units
  double duration_s = 0;
  int frames = 0;
};

// `travel`: the joint and forward axis that carry the character (the graph
// database's, so output and sources are measured on the same joint). `path`
// may be empty (no path metrics).
MotionQuality MeasureQuality(const core::Motion& motion, const core::TravelFrame& travel,
                             const std::vector<Eigen::Vector2d>& path = {});

}  // namespace mg::graph
