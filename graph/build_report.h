// BuildReport: what a graph build did, for people (CLI table / JSON, `mograph info`)
// and for the graph file (graph_file.h stores it next to the graph).
//
// The fields are listed once, in VisitBuildReport below: the graph file's report
// section, the API's JSON (api/report_json.h) and its OpenAPI schema are written
// from that list. A new field goes in the struct and in the list.
#pragma once

#include <concepts>
#include <string>
#include <type_traits>
#include <vector>

namespace mg::graph {

struct StageTime {
  std::string stage;   // a name of kBuildStages (build_stages.h): "load", "hygiene", ... "graph"
  double seconds = 0;  // wall time
};

// Frame counts are at the working frame rate unless they say "source".
struct BuildReport {
  // Input.
  int clips_in = 0;                   // clips handed to BuildGraph
  long long source_frames_in = 0;     // their frames, at their own frame rates
  // Hygiene.
  int hygiene_clips_flagged = 0;      // clips with at least one finding
  long long hygiene_frames_dropped = 0;  // source frames removed by trimming
  std::vector<std::string> hygiene_findings;  // one line each: "07_12: frames 1..1: all channels zero"
  std::vector<std::string> rejected_clips;    // "name: reason" (other skeleton, too short, ...)
  std::vector<std::string> notes;             // other warnings ("contacts: no feet found, not used")
  // Database (after hygiene + resampling).
  int pieces = 0;                     // clean pieces in the database (a clip may split in several)
  int frames_in = 0;                  // working-rate frames in the database
  double fps = 0;                     // working frame rate (Hz)
  int window_frames = 0;              // k
  int num_joints = 0;
  double body_length = 0;             // standing height read from the frames (BodyFacts), file units
  double units_per_metre = 0;         // estimated from the legs (core/body_analysis.h), 0 = not estimated
  std::string up_axis;                // the clips' up axis: "+Y", "+Z", ... (detected or stated)
  int mirrored_clips = 0;             // left-right mirrored pieces added (BuildParams::mirror); the last ones
  // Transitions.
  std::string mode_used;              // "dense" / "candidates"
  long long pairs_evaluated = 0;
  double threshold = 0;               // relative (RMS distance / body length)
  double threshold_units = 0;         // same threshold, file units
  std::string threshold_mode;         // "fixed" / "auto: ..." (as the distance kernel reports it)
  int local_minima = 0;               // canonical minima before the threshold and contact filter
  int dropped_by_contacts = 0;        // minima dropped because the foot contacts differ
  int dropped_no_blend_room = 0;      // minima below the threshold too near a clip end for their blend
  int candidate_transitions = 0;
  // Graph (largest SCC).
  int transitions = 0;                // kept
  int nodes = 0, edges = 0;
  int frames_kept = 0;                // frames on kept clip edges
  int clips_kept = 0;                 // database pieces with kept frames
  double scc_share = 0;               // frames_kept / frames_in
  int frames_discarded = 0;           // frames_in - frames_kept
  int clips_discarded = 0;            // pieces - clips_kept
  int mirror_transitions = 0;         // kept transitions with an end in a mirrored piece
  // Time.
  std::vector<StageTime> stages;
  double total_seconds = 0;
};

// Calls v(name, field, description) for every field of `r` (a BuildReport, const or
// not), in the order of the graph file's report section. name: the key in the file
// and the JSON. Field types: int, long long, double, std::string,
// std::vector<std::string> and std::vector<StageTime> (stages).
template <class Report, class Visitor>
void VisitBuildReport(Report& r, Visitor&& v) {
  v("clips_in", r.clips_in, "clips handed to the build");
  v("source_frames_in", r.source_frames_in, "their frames, at their own frame rates");
  v("hygiene_clips_flagged", r.hygiene_clips_flagged, "clips with at least one hygiene finding");
  v("hygiene_frames_dropped", r.hygiene_frames_dropped, "source frames removed by hygiene trimming");
  v("hygiene_findings", r.hygiene_findings, "one line per finding: \"clip: kind: frames ...\"");
  v("rejected_clips", r.rejected_clips, "\"name: reason\" per clip or piece not used");
  v("notes", r.notes, "other warnings");
  v("pieces", r.pieces, "clean pieces in the database");
  v("frames_in", r.frames_in, "working-rate frames in the database");
  v("fps", r.fps, "working frame rate (Hz)");
  v("window_frames", r.window_frames, "window / blend length k (frames)");
  v("num_joints", r.num_joints, "joints of the database skeleton");
  v("body_length", r.body_length, "Skeleton::CharacteristicLength (file units)");
  v("units_per_metre", r.units_per_metre, "file units per metre, estimated from the frames: the leg bones from the travel joint to the ankle over 0.95 m, or without feet the standing height over 1.50 m (0 = not estimated)");
  v("up_axis", r.up_axis, "the clips' up axis as used by the build: +Y, +Z, ... (detected or stated; empty = not determined)");
  v("mirrored_clips", r.mirrored_clips, "left-right mirrored copies of the pieces added by the mirror option (counted in pieces)");
  v("mode_used", r.mode_used, "transition search: dense or candidates");
  v("pairs_evaluated", r.pairs_evaluated, "distance-matrix entries computed");
  v("threshold", r.threshold, "transition threshold, relative (RMS distance / body length)");
  v("threshold_units", r.threshold_units, "the same threshold in file units");
  v("threshold_mode", r.threshold_mode, "fixed, or auto: the rule and what it resolved to");
  v("local_minima", r.local_minima, "local minima before the threshold and contact filter");
  v("dropped_by_contacts", r.dropped_by_contacts, "minima dropped because the foot contacts differ");
  v("dropped_no_blend_room", r.dropped_no_blend_room, "minima below the threshold dropped because they lie too near a clip end for the blend their cost asks for (max_blend_scale)");
  v("candidate_transitions", r.candidate_transitions, "transitions below the threshold");
  v("transitions", r.transitions, "transitions kept in the largest strongly connected component");
  v("nodes", r.nodes, "graph nodes");
  v("edges", r.edges, "graph edges (clip pieces and transitions)");
  v("frames_kept", r.frames_kept, "frames on kept clip edges");
  v("clips_kept", r.clips_kept, "database pieces with kept frames");
  v("scc_share", r.scc_share, "frames_kept / frames_in");
  v("frames_discarded", r.frames_discarded, "frames_in - frames_kept");
  v("clips_discarded", r.clips_discarded, "pieces - clips_kept");
  v("mirror_transitions", r.mirror_transitions, "kept transitions with an end in a mirrored piece");
  v("stages", r.stages, "wall time per build stage (seconds)");
  v("total_seconds", r.total_seconds, "wall time of the whole build (seconds)");
}

// The same lists under the name generic writers use (api/fields_json.h).
template <class S, class V>
  requires std::same_as<std::remove_const_t<S>, StageTime>
void VisitFields(S& s, V&& v) {
  v("stage", s.stage, "stage name (build_stages.h kBuildStages)");
  v("seconds", s.seconds, "its wall time (seconds)");
}
template <class S, class V>
  requires std::same_as<std::remove_const_t<S>, BuildReport>
void VisitFields(S& r, V&& v) {
  VisitBuildReport(r, v);
}

}  // namespace mg::graph
