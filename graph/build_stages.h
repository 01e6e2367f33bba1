// The graph build as a pipeline of stages, each callable alone:
//
//   Load -> Clean -> Resample -> Database -> Contacts -> Transitions -> Graph -> Save
//
// Each stage is one function with a typed input and output. BuildGraph
// (graph_builder.h) runs Clean .. Graph; BuildGraphFromFiles adds Load; the CLI, the
// server and the benchmarks save with SaveStage / SaveGraph. Tests build databases
// with the same stages the builder uses, so no second pipeline can drift from it.
//
// Common contract of the stages that take them:
//   report  fields of BuildReport the stage owns (named at each stage) are set or
//           appended to; other fields are left alone. May be null.
//   ctx     progress (fraction of this stage in [0, 1], called from the calling
//           thread) and cancellation (kCancelled "build: cancelled" once *cancel is
//           true, polled between work items). Default: neither.
// Errors name the clip or parameter involved. Results never depend on the number of
// threads a stage uses.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string_view>
#include <vector>

#include "core/motion.h"
#include "core/result.h"
#include "graph/build_params.h"
#include "graph/build_report.h"
#include "graph/motion_database.h"
#include "graph/motion_graph.h"
#include "graph/transition_finder.h"

namespace mg::graph {

// ---------------------------------------------------------------- stage list

enum class BuildStage : unsigned char { kLoad, kClean, kResample, kDatabase, kContacts, kTransitions, kGraph, kSave };

struct BuildStageInfo {
  BuildStage stage;
  // The stage's name in progress callbacks, BuildReport::stages, the CLI's progress
  // lines and the server's job stage ("hygiene" is the Clean stage, "contacts" the
  // per-frame features).
  const char* name;
  // The stage's share of BuildGraph's progress, in [0, 1]: Clean .. Graph sum to 1
  // (roughly their share of the wall time); Load and Save run outside BuildGraph: 0.
  double weight;
};

// Every stage, in pipeline order. The server's progress and the CLI's progress lines
// take their names from here.
inline constexpr std::array<BuildStageInfo, 8> kBuildStages = {{
    {BuildStage::kLoad, "load", 0},
    {BuildStage::kClean, "hygiene", 0.05},
    {BuildStage::kResample, "resample", 0.05},
    {BuildStage::kDatabase, "database", 0.05},
    {BuildStage::kContacts, "contacts", 0.05},
    {BuildStage::kTransitions, "transitions", 0.7},
    {BuildStage::kGraph, "graph", 0.1},
    {BuildStage::kSave, "save", 0},
}};

// A clip of another actor with the same joints as `target` played on `target`, as the
// Database stage retargets other actors' clips: each joint's rotation re-expressed so
// that target's bones point where the clip's do, the root translation scaled by the
// ratio of leg lengths (feet from target's body facts). Used for poses given as frames
// of files (graph/pose_match.h). The same motion when it is already on `target`.
core::Motion RetargetOnto(const core::Motion& m, const core::SkeletonPtr& target);

const char* BuildStageName(BuildStage stage);

// Progress and cancellation of one stage (see the contract above).
struct StageContext {
  // The fraction of this stage done, in [0, 1], from the calling thread; may be empty.
  std::function<void(double)> progress;
  // Polled between work items; once true the stage fails with kCancelled. May be null.
  const std::atomic<bool>* cancel = nullptr;

  bool cancelled() const { return cancel && cancel->load(std::memory_order_relaxed); }
  void Progress(double fraction) const;  // clamps to [0, 1]; no-op without a callback
};

// Clips with one source record each (same size, same order).
struct ClipSet {
  std::vector<core::Motion> clips;  // each with its own skeleton, frame rate and name
  // Per clip: its name and where it came from (path, checksum, source fps, first
  // source frame and length of a piece; motion_database.h ClipSource).
  std::vector<ClipSource> sources;
};

// Per global database frame (MotionDatabase order): bit f set = foot f (0 left,
// 1 right) planted. Empty = contacts not used.
using ContactMask = std::vector<uint8_t>;

// ---------------------------------------------------------------- stages

// Load. Each entry is a .bvh file or a directory (all *.bvh directly in it, sorted by
// name; no recursion). Sources get name = file stem (made unique), path, FNV-1a 64
// checksum of the file bytes and the source fps. Fails (kNotFound / kIo / the
// parser's error) on the first unreadable file, or when no file is found.
Result<ClipSet> LoadStage(const std::vector<std::filesystem::path>& files_or_dirs);

// Clean. Input: clips as read (any frame rate, layout, up axis); sources may be empty
// (names taken from the clips). First every clip is put in canonical form
// (CanonicalizeClips: Y up, the travel joint as root, body facts read from the frames,
// params.up_axis); report: notes gets one "layout: ..." line per joint structure.
// Output: the clean pieces (params.trim_hygiene: core hygiene cuts
// out bad frames and splits at jumps; pieces named "clip", "clip#2", ...; pieces
// shorter than params.min_clip_frames_used() at the working rate are dropped).
// report: clips_in, source_frames_in, hygiene_clips_flagged, hygiene_frames_dropped,
// hygiene_findings, rejected_clips. Fails with kInvalidArgument on no clips or a
// source count other than the clip count.
Result<ClipSet> CleanStage(ClipSet input, const BuildParams& params, BuildReport* report = nullptr,
                           const StageContext& ctx = {});

// Resample: every piece to params.fps (core::Resample); pieces that end up shorter than
// params.min_clip_frames_used() are rejected. report: rejected_clips.
Result<ClipSet> ResampleStage(ClipSet pieces, const BuildParams& params, BuildReport* report = nullptr,
                              const StageContext& ctx = {});

// Database: one skeleton for all clips, then MotionDatabase::Finalize. Input: clips at
// params.fps; sources may be empty (names taken from the clips). Clips are grouped by
// structure (joint names and parents); the structure holding the most frames wins,
// the others are rejected by name. Inside it the subject (exact offsets) with the
// most frames gives the reference skeleton; other subjects are retargeted onto it
// (params.merge_subjects, RetargetOnto) or rejected. Channel layouts may differ (merged).
// report: rejected_clips, notes, pieces, frames_in, fps, window_frames, num_joints,
// body_length. Fails with kInvalidArgument when no clip is left.
Result<std::shared_ptr<MotionDatabase>> DatabaseStage(ClipSet clips, const BuildParams& params,
                                                      BuildReport* report = nullptr, const StageContext& ctx = {});

// Contacts (the per-frame features beside the pose cloud): foot joints
// (core::DetectFootJoints) and their contacts per frame. Empty when params.contacts
// is off or no feet are found (report: notes says why).
Result<ContactMask> ContactsStage(const MotionDatabase& db, const BuildParams& params, BuildReport* report = nullptr,
                                  const StageContext& ctx = {});

// Transitions: FindTransitions with the builder's parameters; the automatic threshold
// is refined by ConnectivityThreshold. report: mode_used, pairs_evaluated, threshold,
// threshold_units, threshold_mode, local_minima, dropped_by_contacts, dropped_no_blend_room,
// candidate_transitions. Errors are prefixed "build: transitions: " (cancellation
// excepted).
Result<TransitionFinderResult> TransitionsStage(const std::shared_ptr<const MotionDatabase>& db, ContactMask contacts,
                                                const BuildParams& params, BuildReport* report = nullptr,
                                                const StageContext& ctx = {});
// Transitions in blocks (a sharded build, sharded_build.h): TransitionBlockStage finds
// the local minima of shard I of N of the frame-pair space (FindTransitionMinima; the
// shards are independent, so they may run on other machines); MergeTransitionsStage
// selects the transitions from every shard's minima (SelectTransitions: threshold,
// contact rule, reference costs) and sets the same report fields as TransitionsStage.
// Together they give TransitionsStage's result whatever the shard count (stage
// timings excepted). Only the dense mode splits (kInvalidArgument for a candidate-mode
// shard count > 1). Errors are prefixed "build: transitions: " (cancellation excepted).
Result<TransitionMinima> TransitionBlockStage(const std::shared_ptr<const MotionDatabase>& db, ContactMask contacts,
                                              const BuildParams& params, const MinimaShard& shard,
                                              const StageContext& ctx = {});
Result<TransitionFinderResult> MergeTransitionsStage(const std::shared_ptr<const MotionDatabase>& db,
                                                     ContactMask contacts, const BuildParams& params,
                                                     std::vector<TransitionMinima> blocks,
                                                     BuildReport* report = nullptr, const StageContext& ctx = {});
// The transition finder's parameters for a build (used by the stages above; an
// automatic threshold keeps the transitions below the cap for ConnectivityStage).
TransitionFinderParams TransitionParamsFor(ContactMask contacts, const BuildParams& params);
// The automatic threshold's second stage, after the finder (TransitionsStage and
// MergeTransitionsStage call it): ConnectivityThreshold on `found`'s below_cap, then
// ApplySecondThreshold (its error, if any). A fixed threshold (no below_cap) leaves
// `found` as it is.
[[nodiscard]] Status ConnectivityStage(const std::shared_ptr<const MotionDatabase>& db, const BuildParams& params,
                       TransitionFinderResult* found);

// Graph: MotionGraph::Build (largest SCC, frozen CSR). report: transitions, nodes,
// edges, frames_kept, clips_kept, scc_share, frames_discarded, clips_discarded; reads
// its threshold, threshold_mode, candidate_transitions, pieces, frames_in for the
// message when no strongly connected component exists (kUnsatisfiable, "... try a
// larger threshold").
Result<MotionGraphPtr> GraphStage(const std::shared_ptr<const MotionDatabase>& db, std::vector<Transition> candidates,
                                  const BuildParams& params, BuildReport* report = nullptr);

// Save: the graph file (graph_file.h SaveGraph: temp file + rename).
Status SaveStage(const MotionGraph& graph, const BuildParams& params, const BuildReport& report,
                 const std::filesystem::path& path);

// Clean + Resample + Database: a finalized database from clips as read, exactly as a
// build makes it.
Result<std::shared_ptr<MotionDatabase>> DatabaseFromClips(ClipSet clips, const BuildParams& params,
                                                          BuildReport* report = nullptr);
// Load + DatabaseFromClips.
Result<std::shared_ptr<MotionDatabase>> DatabaseFromFiles(const std::vector<std::filesystem::path>& files_or_dirs,
                                                          const BuildParams& params, BuildReport* report = nullptr);

// ---------------------------------------------------------------- auto threshold

// The automatic threshold's second stage (ConnectivityStage):
// the density rule alone (ResolveAutoThreshold) can leave most of a database outside
// the largest strongly connected component, i.e. unreachable by any search. So the
// threshold is raised, if needed, to the smallest one at which the largest SCC holds
// `share` of the frames (BuildParams::connectivity, default kAutoSccShare):
//   t = min { c >= first_stage : scc_share(transitions costing < c) >= share },
// searched over the candidates' own costs (bisection: the largest SCC only grows as
// transitions are added). When even every candidate below `cap` (the finder's
// BelowCapTransitions::cap: kAutoThresholdMax scaled to the longest blend) gives a
// smaller share, the target becomes the share that all of them give: the smallest
// threshold with the most connectivity the cap allows. Unit- and skeleton-free like
// the first stage; the description says what it found. candidates / minimum_cost: as
// BelowCapTransitions holds them (a transition is in at threshold c when its
// minimum_cost < c).
inline constexpr double kAutoSccShare = kDefaultConnectivity;
AutoThreshold ConnectivityThreshold(const std::shared_ptr<const MotionDatabase>& database,
                                    const std::vector<Transition>& candidates, const std::vector<float>& minimum_cost,
                                    double first_stage, int window_frames, double share, double cap);

}  // namespace mg::graph
