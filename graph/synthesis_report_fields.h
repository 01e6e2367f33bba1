// The synthesis report's fields, listed once (synthesis_request.h has the structs):
// VisitFields(x, v) calls v(name, field, description) for every field of a
// SynthesisReport, SegmentInfo, SearchStats or ConstraintError (const or not), in the
// order of the struct. name: the key in the API's JSON report (format "json" of
// POST /v1/graphs/{id}/synthesize), in `mograph synth --report` and in the OpenAPI
// schema SynthesisReport, which api/report_json.cc writes from these lists. A field
// added to a struct and not here fails tests/api/report_json_test.cc.
#pragma once

#include <concepts>
#include <type_traits>

#include "graph/synthesis_request.h"

namespace mg::graph {

template <class S, class V>
  requires std::same_as<std::remove_const_t<S>, SegmentInfo>
void VisitFields(S& s, V&& v) {
  v("clip", s.clip, "the clip this piece plays");
  v("begin", s.begin, "first frame of the piece (graph frames: the graph's frame rate)");
  v("end", s.end, "one past its last frame (graph frames)");
  v("transition", s.transition, "a blended transition window leaving the clip at begin");
  v("source_clip", s.source_clip, "the source file's clip name (the piece name without its #2 suffix)");
  v("source_begin", s.source_begin, "begin in the source file's frames at its own rate (GET /v1/clips/{id} numbering)");
  v("source_end", s.source_end, "one past the source frame of the piece's last frame");
}

template <class S, class V>
  requires std::same_as<std::remove_const_t<S>, SearchStats>
void VisitFields(S& s, V&& v) {
  v("expanded", s.expanded, "best-first search nodes expanded (all rounds); never over max_expansions");
  v("greedy_steps", s.greedy_steps,
    "greedy descent steps (each round's incumbent, the rounds after the budget): not budgeted");
  v("seconds", s.seconds, "wall-clock search time (seconds)");
  v("deadline_hit", s.deadline_hit, "a round stopped or narrowed by deadline_ms: the walk is the best found in time");
  v("budget_hit", s.budget_hit, "a round stopped or narrowed by max_expansions: the walk is the best found within it");
  v("rounds", s.rounds, "horizon rounds (path following) or search passes (constraints)");
  v("replans", s.replans, "path following: plain rounds whose plan stood still, searched again with the long horizon");
  v("backtracks", s.backtracks,
    "path following: stall recoveries that went back and searched a stretch again (each costs several rounds)");
  v("narrowed_rounds", s.narrowed_rounds,
    "path following: rounds searched at a narrower beam because the limits left less than a full round takes");
}

// JSON names in body lengths (bl, core/body_analysis.h) end in _bl, as the structs'.
template <class S, class V>
  requires std::same_as<std::remove_const_t<S>, PathFittingReport>
void VisitFields(S& f, V&& v) {
  v("applied", f.applied, "path fitting bent the walk toward the path");
  v("max_offset", f.max_offset, "largest position offset, file units");
  v("max_offset_bl", f.max_offset_bl, "the same in body lengths");
  v("max_heading_deg", f.max_heading_deg, "largest heading change (degrees)");
  v("max_speed_change", f.max_speed_change, "largest relative change of a frame's floor step");
  v("max_extra_turn_deg_s", f.max_extra_turn_deg_s, "largest added turning rate (degrees per second)");
  v("mean_error_before_bl", f.mean_error_before_bl, "mean distance to the matched path point before fitting (body lengths)");
  v("mean_error_after_bl", f.mean_error_after_bl, "the same after fitting (body lengths)");
  v("guard_rounds", f.guard_rounds,
    "acceleration guard: rounds that scaled the correction down where a joint passed the sources' largest acceleration "
    "(0: none needed)");
  v("guard_gave_up", f.guard_gave_up, "acceleration guard: its last round still left a joint beyond the limit (kept)");
}

// The text of an enum field in the JSON and the schema (api/fields_json.h finds it by
// argument-dependent lookup).
inline const char* FieldText(ConstraintKind kind) { return ConstraintKindName(kind); }

template <class S, class V>
  requires std::same_as<std::remove_const_t<S>, ConstraintError>
void VisitFields(S& c, V&& v) {
  v("kind", c.kind, "pose, location, facing, duration or path");
  v("index", c.index, "index into the request's list of that kind");
  v("error", c.error,
    "how far off: seconds off the window (pose, duration), file units (location), radians (facing), progress "
    "shortfall (path)");
  v("satisfied", c.satisfied,
    "met within its stated tolerance (docs/api.md); path: ends within 0.5 bl of the path's end with at most 0.5 bl "
    "of it left (graph/path_constraint.h)");
  v("detail", c.detail, "what was measured, in words");
}

template <class S, class V>
  requires std::same_as<std::remove_const_t<S>, SynthesisReport>
void VisitFields(S& r, V&& v) {
  v("segments", r.segments, "the pieces of the output, in order");
  v("transitions_used", r.transitions_used, "transitions taken");
  v("frames", r.frames, "output frames");
  v("duration_s", r.duration_s, "(frames - 1) / fps, seconds");
  v("fps", r.fps, "output frame rate (Hz)");
  v("path_error_mean", r.path_error_mean,
    "mean distance from the character's floor position to the path, per output frame (file units)");
  v("path_error_max", r.path_error_max, "largest of those distances (file units)");
  v("final_distance", r.final_distance, "distance from the last floor position to the last path point (file units)");
  v("path_error_mean_bl", r.path_error_mean_bl, "path_error_mean in body lengths");
  v("path_error_max_bl", r.path_error_max_bl, "path_error_max in body lengths");
  v("arc_error_mean", r.arc_error_mean,
    "Kovar's arc-length error: mean distance to the path point at the walk's own travelled distance (file units)");
  v("arc_error_max", r.arc_error_max, "largest arc-length error (file units)");
  v("arc_error_sum_sq", r.arc_error_sum_sq,
    "sum over frames of the squared arc-length error (the search objective's path term), file units squared");
  v("arc_error_mean_bl", r.arc_error_mean_bl, "arc_error_mean in body lengths");
  v("arc_error_max_bl", r.arc_error_max_bl, "arc_error_max in body lengths");
  v("progress", r.progress, "share of the path's arc length covered where the output ends, 0..1 (0 without a path)");
  v("search", r.search, "what the search did");
  v("fitting", r.fitting, "what path fitting changed (zero when off or without a path)");
  v("constraints", r.constraints, "how well each constraint was met");
  v("warnings", r.warnings, "what the caller should know: a walk that stops short, a lowered deadline, ...");
}

}  // namespace mg::graph
