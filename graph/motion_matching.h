// Motion matching (Büttner & Clavet 2015; Holden et al. 2020's controller) on a
// motion graph's database: the character plays database frames one after the
// other; every search_interval_s (and whenever the next frame is not a
// candidate) the current frame's pose features plus the desired future
// trajectory form a query (feature_database.h), the nearest candidate frame
// (feature_search.h) is found, and when it is cheaper than carrying on (and not
// just the next few frames of the same clip) playback switches to it.
//
// Placement. The played frame (clip c, frame f) is moved onto the world floor
// by a FloorTransform W (clip -> world). At a switch to (B, b) the new W' puts
// B's travel-joint floor sample of frame b exactly where the old clip's next
// frame would have been (position and heading: core::AlignFloor), so the floor
// trajectory continues. The pose difference at the switch (the old clip's
// next frame against the new clip's frame, both placed, with their velocities)
// is inertialized (core/inertialization.h, half-life halflife_s): output =
// placed source + decaying offset, positions and velocities continuous.
//
// Desired trajectory: world floor positions and headings at +F_k frames
// (FeatureDatabase::future_frames), converted to the character's current floor
// frame (W applied to the played frame's floor sample) for the query.
// Deterministic: no randomness, ties go to the lowest global frame.
//
// Threading: a MotionMatcher is one character's state (a session, one request);
// the graph and its MatchingTables (its serving bundle's, serving_graph.h) are
// shared read-only.
#pragma once

#include <array>
#include <atomic>
#include <optional>
#include <string>

#include "core/floor_transform.h"
#include "core/inertialization.h"
#include "core/motion.h"
#include "core/result.h"
#include "graph/feature_search.h"
#include "graph/motion_graph.h"
#include "graph/serving_graph.h"

namespace mg::graph {

struct MotionMatchingOptions {
  std::optional<FeatureWeights> weights;   // default: the features' default weights
  double search_interval_s = 0.1;          // seconds between searches
  double halflife_s = 0.1;                 // inertialization half-life, seconds (0: no inertialization)
  double ignore_near_s = 0.2;              // a match within this of the next frame of the same clip is no switch
};
// The options' ranges; the message names the member under `field` (the request's
// path, "matching.search_interval_s: expected (0, 10] s, got 0").
Status ValidateMotionMatchingOptions(const MotionMatchingOptions& options, const std::string& field = "matching");

// Desired future: world floor positions (x, z, file units) and headings
// (radians, atan2(fx, fz)) at +F_1, +F_2, +F_3 frames.
struct DesiredTrajectory {
  std::array<Eigen::Vector2d, kTrajectorySamples> position;
  std::array<double, kTrajectorySamples> heading{};
};

class MotionMatcher {
 public:
  // Starts at frame `frame` of clip `clip` of serving.graph(), placed by
  // `placement`; reads the bundle's graph and matching tables, which must outlive
  // the matcher (a session keeps the ServingGraphPtr). Errors: kFailedPrecondition
  // when the bundle has no matching tables (its matching_error()), kInvalidArgument
  // for a clip / frame out of range or bad options.
  static Result<MotionMatcher> Create(const ServingGraph& serving, int clip, int frame,
                                      const core::FloorTransform& placement, const MotionMatchingOptions& options);

  // Advances one frame: searches when due, then returns the output pose of the
  // new current frame (world, the graph skeleton's layout).
  core::Pose Step(const DesiredTrajectory& desired);
  // The played frame placed in the world, without the inertialization offsets.
  core::Pose Current() const;

  // The played frame (before Step: the start frame).
  int clip() const { return clip_; }
  int frame() const { return frame_; }
  // The played frame's travel-joint floor sample in the world (offsets excluded).
  Eigen::Vector2d position() const;
  double heading() const;
  // The played frame's travel speed on the floor, file units / s (from its features).
  double speed() const;
  const core::FloorTransform& placement() const { return W_; }
  int switches() const { return switches_; }
  int searches() const { return searches_; }
  double search_seconds() const { return search_seconds_; }
  // true when the last Step switched clips.
  bool switched() const { return switched_; }
  const MatchingTables& tables() const { return *tables_; }
  double frame_time() const { return graph_->database().frame_time; }

 private:
  MotionMatcher() = default;
  core::Pose Placed(int clip, int frame, const core::FloorTransform& W) const;

  const MotionGraph* graph_ = nullptr;
  const MatchingTables* tables_ = nullptr;
  MotionMatchingOptions options_;
  std::array<float, kFeatureDims> w2_{};
  int clip_ = 0, frame_ = 0;
  core::FloorTransform W_;
  core::Inertializer inertializer_;
  int interval_frames_ = 3, since_search_ = 1 << 30, ignore_near_frames_ = 6;
  int switches_ = 0, searches_ = 0;
  double search_seconds_ = 0;
  bool switched_ = false;
};

struct SynthesisRequest;
struct SynthesisResult;
// Path following by motion matching (request.method = kMotionMatching,
// synthesis.h): starts like the graph search (ResolveStart), then steps a
// MotionMatcher whose desired trajectory is the request's polyline ahead of the
// character: with s the character's arc position (its floor position projected
// on the polyline, tracked forward), P(s + v t_k) and the polyline's direction
// there for t_k = F_k frames, v = the character's current speed clamped to
// [v_ref, 2 v_ref], v_ref = the mean floor speed of the database's candidate
// frames that move (faster than 0.1 body length / s). Ends when the character
// is within 0.25 body length of the path's end after passing 0.5 body length
// before it, or at the graph search's safety cap. Foot cleanup (foot_cleanup.h)
// with the played clips' contact labels, then the same report figures as the
// graph search; transitions_used = switches, one segment per played piece,
// search.rounds = search.expanded = feature searches, search.seconds = their time.
Result<SynthesisResult> SynthesizeMotionMatching(const ServingGraph& serving, const SynthesisRequest& request,
                                                 const std::atomic<bool>* cancel);

}  // namespace mg::graph
