// BuildReport: what a graph build did, for people (CLI table / JSON, `mograph info`)
// and for the graph file (graph_file.h stores it next to the graph).
#pragma once

#include <string>
#include <vector>

namespace mg::graph {

struct StageTime {
  std::string stage;   // "hygiene", "resample", "database", "contacts", "transitions", "graph"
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
  // Transitions.
  std::string mode_used;              // "dense" / "candidates"
  long long pairs_evaluated = 0;
  double threshold = 0;               // relative (RMS distance / body length)
  double threshold_units = 0;         // same threshold, file units
  std::string threshold_mode;         // "fixed" / "auto: ..." (as the distance kernel reports it)
  int local_minima = 0;               // canonical minima before the threshold and contact filter
  int dropped_by_contacts = 0;        // minima dropped because the foot contacts differ
  int candidate_transitions = 0;
  // Graph (largest SCC).
  int transitions = 0;                // kept
  int nodes = 0, edges = 0;
  int frames_kept = 0;                // frames on kept clip edges
  int clips_kept = 0;                 // database pieces with kept frames
  double scc_share = 0;               // frames_kept / frames_in
  int frames_discarded = 0;           // frames_in - frames_kept
  int clips_discarded = 0;            // pieces - clips_kept
  // Time.
  std::vector<StageTime> stages;
  double total_seconds = 0;
};

}  // namespace mg::graph
