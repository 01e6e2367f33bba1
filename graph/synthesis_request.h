// Synthesis requests and reports: what a user asks for ("walk along this floor
// polyline", "be at this pose at t = 2 s", "last exactly 8 s") and what the
// synthesis says it did. Plain data; Synthesize (synthesis.h) consumes it.
//
// Frames and units: floor positions are (x, z) in the graph's file units (Y up,
// floor = XZ plane), in the world frame of the output clip. Headings are yaw
// angles in radians, atan2(fx, fz): 0 faces +Z, positive turns toward +X (see
// core/floor_transform.h). Times are seconds from the first output frame.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/motion.h"
#include "core/result.h"
#include "graph/motion_graph.h"
#include "graph/motion_matching.h"
#include "graph/walk_renderer.h"
#include "graph/path_fitting.h"
#include "graph/search_controls.h"
#include "graph/search_stats.h"
#include "graph/walk.h"

namespace mg::graph {

// Where the walk starts: the node of clip `clip` nearest a position in it (walks
// start at nodes). The position is one of frame, source_frame, source_time_s; the
// source ones, when set, are mapped to the piece and graph frame that hold them
// (source_frames.h) and frame is then ignored.
struct StartSpec {
  std::string clip;  // a clip of the graph's database, by name (core::Motion::name)
  int frame = -1;    // graph frames (the working rate, after hygiene trimming); -1: the clip's first node
  std::optional<int> source_frame = std::nullopt;       // a frame of the source file, at the file's own rate
  std::optional<double> source_time_s = std::nullopt;   // seconds into the source file
};

// Pass through one pose at time time_s +- tolerance_s: the graph frame nearest frame
// `frame` of clip `clip` (the output frame that plays that clip frame, or the nearest
// one on that clip), or, with `pose` set, the graph frame nearest that pose. Several
// pose constraints are met in time order.
struct PoseConstraint {
  std::string clip;  // by name, as StartSpec::clip; ignored when `pose` is set
  int frame = 0;     // graph frames of `clip`; ignored when source_frame / source_time_s or `pose` is set
  double time_s = 0;           // when the walk plays the pose, seconds from its first output frame
  double tolerance_s = 0.2;    // seconds either side of time_s
  // A pose given as motion on the graph skeleton's joints (e.g. BVH text): frame
  // `pose_frame` of it. Synthesize finds the clip and frame nearest it (pose_match.h);
  // the report's constraint detail names them and the match's distance.
  std::shared_ptr<const core::Motion> pose = nullptr;
  int pose_frame = 0;
  std::optional<int> source_frame = std::nullopt;       // in the source file of `clip`, as StartSpec's
  std::optional<double> source_time_s = std::nullopt;
};

// Be at a floor position at a time, optionally facing a heading.
struct LocationConstraint {
  Eigen::Vector2d position{0, 0};  // world floor (x, z), file units
  double time_s = 0;               // seconds from the first output frame (the output frame nearest it)
  // How near `position` counts as there, file units; < 0: 0.25 body length (the
  // skeleton's CharacteristicLength()).
  double tolerance = -1;
  std::optional<double> facing_rad;  // world heading, radians (atan2(fx, fz)); none: any facing
  double facing_tolerance_rad = 0.5;  // radians either side of facing_rad
};

// Limits every front end applies (ValidateRequest and the API's JSON parser).
inline constexpr double kMaxOutputFps = 240;    // the highest output frame rate, frames per second
inline constexpr double kMaxHorizonS = 30;      // the longest search horizon (horizon_s), seconds

// How a walk is made: the graph search (path_search.h, constraint_search.h) or
// motion matching on the same database (motion_matching.h; paths only).
enum class SynthesisMethod { kGraphSearch, kMotionMatching };

// The search controls (SearchControls: seed, deadline_ms, max_expansions,
// horizon_s, commit_s) are the request's own fields, passed on to the search.
struct SynthesisRequest : SearchControls {
  SynthesisMethod method = SynthesisMethod::kGraphSearch;
  MotionMatchingOptions matching;                 // kMotionMatching: weights, search interval, half-life
  TransitionStyle transitions = TransitionStyle::kBlend;  // kGraphSearch: how transitions are rendered
  // Floor polyline (x, z), file units, world. >= 2 points unless other
  // constraints (poses, locations, duration) drive the walk; then it may be empty.
  std::vector<Eigen::Vector2d> path;
  std::optional<StartSpec> start;                 // default: graph.default_start_node()
  // Where the start node's first floor sample is placed and which way its start
  // direction (see synthesis.h) points. Defaults: path[0], along the first
  // segment; without a path the start clip's own placement.
  std::optional<Eigen::Vector2d> start_position;
  std::optional<double> start_heading_rad;
  std::vector<PoseConstraint> poses;
  std::vector<LocationConstraint> locations;
  std::optional<double> duration_s;               // the walk lasts exactly this, seconds (+- one output frame)
  double fps = 0;                                 // output frame rate, frames per second; 0 = the graph's
  bool foot_cleanup = true;                       // foot-skate cleanup in the renderer
  bool path_fitting = true;                       // bend the walk toward the path after the search (path_fitting.h)
};

// One piece of the output, in the order played: consecutive clip edges that continue
// one clip are one piece, and each transition's blend window is one.
struct SegmentInfo {
  std::string clip;        // the clip played (a transition: the clip it leaves)
  int begin = 0, end = 0;  // its frames [begin, end), graph frames (the graph's rate)
  bool transition = false; // a blended transition window leaving `clip` at `begin`
  // The same piece in the source file's numbering: the file (clip's name without the
  // "#2" piece suffix) and frames at the file's rate, source_end the source frame of
  // the last frame played + 1.
  std::string source_clip = "";
  int source_begin = 0, source_end = 0;
};

// Which constraint a ConstraintError reports on. The report's JSON and the CLI write it
// as ConstraintKindName's text.
enum class ConstraintKind : unsigned char { kPose, kLocation, kFacing, kDuration, kPath };

// "pose", "location", "facing", "duration", "path".
constexpr const char* ConstraintKindName(ConstraintKind kind) {
  switch (kind) {
    case ConstraintKind::kPose: return "pose";
    case ConstraintKind::kLocation: return "location";
    case ConstraintKind::kFacing: return "facing";
    case ConstraintKind::kDuration: return "duration";
    case ConstraintKind::kPath: return "path";
  }
  return "?";
}

// How well one constraint was met. index: into the request's list of that kind
// (poses, locations; a facing shares its location's index; 0 for duration and path).
// error: seconds off the window (pose), file units (location), radians (facing),
// seconds (duration), progress shortfall (path).
struct ConstraintError {
  ConstraintKind kind = ConstraintKind::kPose;
  int index = 0;
  double error = 0;
  bool satisfied = false;
  std::string detail;
};

struct SynthesisReport {
  std::vector<SegmentInfo> segments;
  int transitions_used = 0;
  int frames = 0;              // output frames
  double duration_s = 0;       // (frames - 1) / fps
  double fps = 0;              // output frame rate
  // Path following (0 without a path), measured on the output (exact
  // definitions in synthesis.h), file units. path_error_*: per output frame, the
  // distance from the character's floor position to the polyline
  // (graph::MeasurePathDeviation's tracked projection); final_distance =
  // |last position - last path point|.
  double path_error_mean = 0, path_error_max = 0, final_distance = 0;
  double path_error_mean_bl = 0, path_error_max_bl = 0;   // the same in body lengths (Skeleton::CharacteristicLength)
  // Kovar's arc-length error (the search objective's path term): per output
  // frame, the distance to the polyline point at the output's own travelled
  // floor distance; arc_error_sum_sq = the sum of its squares (file units^2).
  double arc_error_mean = 0, arc_error_max = 0, arc_error_sum_sq = 0;
  double arc_error_mean_bl = 0, arc_error_max_bl = 0;     // in body lengths
  double progress = 0;         // covered arc length of the polyline (where the output ends, projected) / its length, 0..1
  SearchStats search;
  PathFittingReport fitting;   // what path fitting changed (path_fitting.h; zero when off or without a path)
  std::vector<ConstraintError> constraints;
  std::vector<std::string> warnings;
};

struct SynthesisResult {
  core::Motion motion;
  SynthesisReport report;
  Walk walk;
};

}  // namespace mg::graph
