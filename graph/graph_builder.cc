#include "graph/graph_builder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <system_error>
#include <thread>
#include <utility>

#include "core/bvh_reader.h"
#include "core/file_io.h"
#include "core/foot_contact.h"
#include "core/hygiene.h"
#include "core/time_warp.h"
#include "graph/graph_file.h"

namespace mg::graph {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string Fmt(double v, int precision = 4) {
  std::ostringstream s;
  s.precision(precision);
  s << v;
  return s.str();
}

bool Cancelled(const std::atomic<bool>* cancel) { return cancel && cancel->load(std::memory_order_relaxed); }
Error CancelledError() { return MakeError(ErrorCode::kCancelled, "build: cancelled"); }

// Times stages and forwards progress.
class Stages {
 public:
  Stages(const BuildProgress& progress, BuildReport* report) : progress_(progress), report_(report) {}
  void Begin(const char* name) {
    name_ = name;
    t0_ = Clock::now();
    Progress(0);
  }
  void Progress(double fraction) const {
    if (progress_) progress_(name_, std::clamp(fraction, 0.0, 1.0));
  }
  void End() {
    Progress(1);
    report_->stages.push_back({name_, Since(t0_)});
  }

 private:
  const BuildProgress& progress_;
  BuildReport* report_;
  std::string name_;
  Clock::time_point t0_;
};

// The skeleton all database clips are expressed on: the reference joints with, for
// every joint that has position channels in any clip, position channels added (so
// no clip's translation data is lost). Same pointer when nothing needs adding.
Result<core::SkeletonPtr> MergedSkeleton(const core::SkeletonPtr& reference,
                                         const std::vector<const core::Motion*>& clips) {
  std::vector<uint8_t> translated(reference->num_joints(), 0);
  bool extra = false;
  for (const core::Motion* m : clips)
    for (int j : m->skeleton().translated_joints())
      if (reference->translation_slot(j) < 0 && !translated[j]) {
        translated[j] = 1;
        extra = true;
      }
  if (!extra) return reference;
  std::vector<core::Joint> joints = reference->joints();
  for (int j = 0; j < reference->num_joints(); ++j)
    if (translated[j])
      joints[j].channels.insert(joints[j].channels.begin(),
                                {core::Channel::kXposition, core::Channel::kYposition, core::Channel::kZposition});
  auto sk = core::Skeleton::Create(std::move(joints));
  if (!sk.ok()) return MakeError(ErrorCode::kInternal, "build: merging channel layouts: " + sk.error().message);
  return core::SkeletonPtr(std::make_shared<const core::Skeleton>(std::move(sk).value()));
}

// The same motion on `target` (same joints): rotations copied, every translation slot
// of `target` filled with the source's local translation of that joint times `scale`.
core::Motion Rebase(const core::Motion& m, const core::SkeletonPtr& target, double scale) {
  if (m.skeleton_ptr() == target && scale == 1) return m;
  core::Motion out(target, m.frame_time(), m.num_frames());
  out.set_name(m.name());
  const int J = m.num_joints();
  const auto& tj = target->translated_joints();
  for (int f = 0; f < m.num_frames(); ++f) {
    for (int j = 0; j < J; ++j) out.rotation(f, j) = m.rotation(f, j);
    for (size_t s = 0; s < tj.size(); ++s) {
      // A joint without position channels in the source keeps the target's offset.
      const bool has = m.skeleton().translation_slot(tj[s]) >= 0;
      out.translation(f, static_cast<int>(s)) = has ? Eigen::Vector3d(scale * m.LocalTranslation(f, tj[s]))
                                                    : target->joint(tj[s]).offset;
    }
  }
  return out;
}

// Same joint names and parents (offsets and channels may differ).
bool SameStructure(const core::Skeleton& a, const core::Skeleton& b) {
  if (a.num_joints() != b.num_joints()) return false;
  for (int j = 0; j < a.num_joints(); ++j)
    if (a.joint(j).name != b.joint(j).name || a.parent(j) != b.parent(j)) return false;
  return true;
}

// Rest-pose height of the root above the lowest joint or End Site (file units): the
// leg length that sets how high the root travels, so translations of another actor
// scale by the ratio of these.
double LegLength(const core::Skeleton& s) {
  const std::vector<Eigen::Vector3d> rest = s.RestPositions();
  double low = rest[0].y();
  for (int j = 0; j < s.num_joints(); ++j) {
    low = std::min(low, rest[j].y());
    if (s.joint(j).end_site) low = std::min(low, rest[j].y() + s.joint(j).end_site->y());
  }
  return rest[0].y() - low;
}

TransitionFinderParams::Mode FinderMode(BuildMode m) {
  switch (m) {
    case BuildMode::kDense: return TransitionFinderParams::Mode::kDense;
    case BuildMode::kCandidates: return TransitionFinderParams::Mode::kCandidates;
    case BuildMode::kAuto: break;
  }
  return TransitionFinderParams::Mode::kAuto;
}

int HardwareThreads() {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(std::min(n, 64u));
}

// Runs f(i) for i in [0, n) on up to HardwareThreads() threads (the caller's among
// them); progress(fraction) is only called from the calling thread. Items are
// independent, so results (stored by index) do not depend on the thread count.
// Stops handing out items once *cancel is set.
template <class F>
void ParallelFor(size_t n, const std::atomic<bool>* cancel, const F& f, const std::function<void(double)>& progress) {
  std::atomic<size_t> next{0}, done{0};
  auto work = [&](bool caller) {
    for (size_t i; !Cancelled(cancel) && (i = next.fetch_add(1)) < n;) {
      f(i);
      const size_t d = done.fetch_add(1) + 1;
      if (caller && progress) progress(static_cast<double>(d) / n);
    }
  };
  const int nt = static_cast<int>(std::min<size_t>(HardwareThreads(), n));
  std::vector<std::thread> threads;
  for (int t = 1; t < nt; ++t) threads.emplace_back(work, false);
  work(true);
  for (auto& t : threads) t.join();
}

}  // namespace

AutoThreshold ConnectivityThreshold(const std::shared_ptr<const MotionDatabase>& database,
                                    const std::vector<Transition>& candidates, const std::vector<float>& minimum_cost,
                                    double first_stage, int window_frames) {
  // Thresholds worth trying: just above each distinct minimum cost >= first_stage
  // (the set kept at c is {minimum_cost < c}), in increasing order.
  std::vector<float> levels;
  for (float c : minimum_cost)
    if (c >= first_stage && c < kAutoThresholdMax) levels.push_back(c);
  std::sort(levels.begin(), levels.end());
  levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
  auto above = [](float c) { return static_cast<double>(std::nextafter(c, std::numeric_limits<float>::infinity())); };
  GraphAssemblyOptions go;
  go.window_frames = window_frames;
  int builds = 0;
  auto share_at = [&](double t) {
    std::vector<Transition> subset;
    for (size_t i = 0; i < candidates.size(); ++i)
      if (minimum_cost[i] < t) subset.push_back(candidates[i]);
    ++builds;
    auto g = MotionGraph::Build(database, std::move(subset), go);
    return g.ok() ? g.value()->stats().scc_share : 0.0;
  };
  AutoThreshold out;
  const double s0 = share_at(first_stage);
  if (s0 >= kAutoSccShare) {
    out.threshold = first_stage;
    out.description = "largest SCC " + Fmt(100 * s0, 3) + " % of the frames >= " + Fmt(100 * kAutoSccShare, 3) +
                      " %: kept";
    return out;
  }
  const double s_max = levels.empty() ? s0 : share_at(above(levels.back()));
  // The share to reach: kAutoSccShare, or when even every transition below the cap
  // does not give that, the most the cap gives (with as few costly transitions as
  // give it).
  const bool reachable = s_max >= kAutoSccShare;
  const double target = reachable ? kAutoSccShare : s_max;
  if (levels.empty() || s0 >= target) {
    out.threshold = first_stage;
    out.description = "largest SCC " + Fmt(100 * s0, 3) + " % of the frames, no larger with more transitions: kept";
    return out;
  }
  // Bisection for the first level whose share reaches the target (share grows with the level).
  size_t lo = 0, hi = levels.size() - 1;  // answer in [lo, hi]; levels[hi] reaches it
  double s_hi = s_max;
  while (lo < hi) {
    const size_t mid = lo + (hi - lo) / 2;
    const double s = share_at(above(levels[mid]));
    if (s >= target) {
      hi = mid;
      s_hi = s;
    } else {
      lo = mid + 1;
    }
  }
  out.threshold = above(levels[hi]);
  if (reachable) {
    out.description = "largest SCC " + Fmt(100 * s0, 3) + " % of the frames < " + Fmt(100 * kAutoSccShare, 3) +
                      " %: raised to " + Fmt(out.threshold) + " (smallest with >= " + Fmt(100 * kAutoSccShare, 3) +
                      " %: " + Fmt(100 * s_hi, 3) + " %; " + std::to_string(builds) + " trial graphs)";
  } else {
    out.description = "largest SCC " + Fmt(100 * s0, 3) + " % of the frames; at most " + Fmt(100 * s_max, 3) +
                      " % (< " + Fmt(100 * kAutoSccShare, 3) + " %) with every transition below the cap " +
                      Fmt(kAutoThresholdMax) + ": raised to " + Fmt(out.threshold) + ", the smallest that gives it (" +
                      std::to_string(builds) + " trial graphs)";
  }
  return out;
}

Result<BuildOutput> BuildGraph(std::vector<core::Motion> clips, std::vector<ClipSource> sources,
                               const BuildParams& params, const BuildProgress& progress,
                               const std::atomic<bool>* cancel) {
  const Clock::time_point t_total = Clock::now();
  MG_RETURN_IF_ERROR(ValidateBuildParams(params));
  if (clips.empty()) return MakeError(ErrorCode::kInvalidArgument, "build: no clips");
  if (sources.empty()) sources.resize(clips.size());
  if (sources.size() != clips.size())
    return MakeError(ErrorCode::kInvalidArgument, "build: expected one source per clip (" +
                                                      std::to_string(clips.size()) + "), got " +
                                                      std::to_string(sources.size()));
  for (size_t c = 0; c < clips.size(); ++c) {
    if (sources[c].name.empty()) sources[c].name = clips[c].name().empty() ? "clip" + std::to_string(c) : clips[c].name();
    if (sources[c].source_fps <= 0 && clips[c].num_frames() > 0) sources[c].source_fps = clips[c].fps();
  }

  BuildOutput out;
  BuildReport& rep = out.report;
  Stages stage(progress, &rep);
  rep.clips_in = static_cast<int>(clips.size());
  rep.fps = params.fps;
  const int k = params.window_frames();
  rep.window_frames = k;
  const int min_frames = params.min_clip_frames_used();

  // --- Hygiene: analyse every clip, cut out the bad frames, split at jumps.
  stage.Begin("hygiene");
  auto usable = [](const core::Motion& m) { return m.skeleton_ptr() && m.num_joints() > 0 && m.num_frames() >= 2; };
  std::vector<core::HygieneReport> hygiene(clips.size());
  ParallelFor(
      clips.size(), cancel, [&](size_t c) { if (usable(clips[c])) hygiene[c] = core::AnalyzeClip(clips[c]); },
      [&](double f) { stage.Progress(0.9 * f); });
  std::vector<core::Motion> pieces;
  std::vector<ClipSource> piece_sources;
  for (size_t c = 0; c < clips.size(); ++c) {
    if (Cancelled(cancel)) return CancelledError();
    const core::Motion& m = clips[c];
    const ClipSource& src = sources[c];
    rep.source_frames_in += m.num_frames();
    if (!usable(m)) {
      rep.rejected_clips.push_back(src.name + ": " + std::to_string(m.num_frames()) + " frames, expected at least 2");
      rep.hygiene_frames_dropped += m.num_frames();
      continue;
    }
    // Shortest piece worth keeping, in this clip's own frames.
    const int min_source_frames =
        std::max(2, static_cast<int>(std::ceil(min_frames * m.fps() / params.fps - 1e-9)));
    const core::HygieneReport& hy = hygiene[c];
    if (!hy.clean()) ++rep.hygiene_clips_flagged;
    for (const core::HygieneFinding& f : hy.findings)
      rep.hygiene_findings.push_back(src.name + ": " + core::HygieneKindName(f.kind) + ": " + f.description);
    std::vector<core::FrameRange> ranges;
    if (params.trim_hygiene) {
      ranges = core::CleanRanges(m, hy, min_source_frames);
    } else if (m.num_frames() >= min_source_frames) {
      ranges.push_back({0, m.num_frames()});
    }
    int kept = 0;
    for (size_t r = 0; r < ranges.size(); ++r) {
      ClipSource ps = src;
      ps.name = r == 0 ? src.name : src.name + "#" + std::to_string(r + 1);
      ps.source_first_frame = src.source_first_frame + ranges[r].begin;
      core::Motion piece = m.Slice(ranges[r].begin, ranges[r].end);
      piece.set_name(ps.name);
      kept += piece.num_frames();
      pieces.push_back(std::move(piece));
      piece_sources.push_back(std::move(ps));
    }
    rep.hygiene_frames_dropped += m.num_frames() - kept;
    if (ranges.empty())
      rep.rejected_clips.push_back(src.name + ": no clean piece of at least " + std::to_string(min_source_frames) +
                                   " frames (" + std::to_string(m.num_frames()) + " frames, " +
                                   std::to_string(hy.findings.size()) + " hygiene findings)");
    clips[c] = core::Motion();  // the pieces hold copies: keep peak memory near one copy of the input
  }
  clips.clear();
  clips.shrink_to_fit();
  stage.End();

  // --- Resample to the working frame rate.
  stage.Begin("resample");
  std::vector<core::Motion> resampled;
  std::vector<ClipSource> resampled_sources;
  std::vector<Status> resample_status(pieces.size());
  ParallelFor(
      pieces.size(), cancel,
      [&](size_t p) {
        core::Motion& m = pieces[p];
        if (std::abs(m.frame_time() * params.fps - 1) <= 1e-9) return;
        auto r = core::Resample(m, params.fps);
        if (!r.ok()) {
          resample_status[p] = r.error();
          return;
        }
        m = std::move(r).value();
        m.set_frame_time(1.0 / params.fps);
        m.set_name(piece_sources[p].name);
      },
      [&](double f) { stage.Progress(f); });
  if (Cancelled(cancel)) return CancelledError();
  for (size_t p = 0; p < pieces.size(); ++p) {
    core::Motion& m = pieces[p];
    if (!resample_status[p].ok())
      return MakeError(resample_status[p].error().code,
                       "build: clip '" + piece_sources[p].name + "': " + resample_status[p].error().message);
    if (m.num_frames() < min_frames) {
      rep.rejected_clips.push_back(piece_sources[p].name + ": " + std::to_string(m.num_frames()) + " frames at " +
                                   Fmt(params.fps) + " fps, expected at least " + std::to_string(min_frames));
      continue;
    }
    resampled.push_back(std::move(m));
    resampled_sources.push_back(std::move(piece_sources[p]));
  }
  pieces.clear();
  stage.End();

  // --- One skeleton. Clips are grouped by structure (joint names and parents); the
  // structure holding the most frames wins, the others are rejected by name. Inside it
  // the subject (exact offsets) with the most frames gives the reference skeleton;
  // other subjects are retargeted onto it (params.merge_subjects) or rejected. Channel
  // layouts may differ (merged).
  stage.Begin("database");
  if (resampled.empty())
    return MakeError(ErrorCode::kInvalidArgument,
                     "build: no usable clip: " +
                         (rep.rejected_clips.empty() ? std::string("all clips were empty")
                                                     : std::to_string(rep.rejected_clips.size()) +
                                                           " rejected, first: " + rep.rejected_clips.front()));
  const size_t n_res = resampled.size();
  auto group_by = [&](auto same, const std::vector<uint8_t>& include, std::vector<int>* group) {
    std::vector<int> reps;
    std::vector<long long> frames;
    group->assign(n_res, -1);
    for (size_t c = 0; c < n_res; ++c) {
      if (!include[c]) continue;
      for (size_t g = 0; g < reps.size() && (*group)[c] < 0; ++g)
        if (resampled[c].skeleton_ptr() == resampled[reps[g]].skeleton_ptr() ||
            same(resampled[c].skeleton(), resampled[reps[g]].skeleton()))
          (*group)[c] = static_cast<int>(g);
      if ((*group)[c] < 0) {
        (*group)[c] = static_cast<int>(reps.size());
        reps.push_back(static_cast<int>(c));
        frames.push_back(0);
      }
      frames[(*group)[c]] += resampled[c].num_frames();
    }
    const int best = static_cast<int>(std::max_element(frames.begin(), frames.end()) - frames.begin());
    return std::make_pair(best, reps[best]);
  };
  std::vector<int> structure, subject;
  const auto [best_structure, structure_rep] =
      group_by([](const core::Skeleton& a, const core::Skeleton& b) { return SameStructure(a, b); },
               std::vector<uint8_t>(n_res, 1), &structure);
  std::vector<uint8_t> in_structure(n_res);
  for (size_t c = 0; c < n_res; ++c) in_structure[c] = structure[c] == best_structure;
  const auto [best_subject, subject_rep] =
      group_by([](const core::Skeleton& a, const core::Skeleton& b) { return a.SameTopology(b); }, in_structure,
               &subject);
  (void)structure_rep;
  // Copies: the entries are moved out below.
  const core::SkeletonPtr ref_skeleton = resampled[subject_rep].skeleton_ptr();
  const std::string ref_name = resampled_sources[subject_rep].name;
  const double ref_leg = LegLength(*ref_skeleton);
  auto db = std::make_shared<MotionDatabase>();
  db->frame_time = 1.0 / params.fps;
  std::vector<uint8_t> use(n_res, 0);
  for (size_t c = 0; c < n_res; ++c)
    use[c] = in_structure[c] && (subject[c] == best_subject || params.merge_subjects);
  {
    std::vector<const core::Motion*> used;
    for (size_t c = 0; c < n_res; ++c)
      if (use[c]) used.push_back(&resampled[c]);
    auto merged = MergedSkeleton(ref_skeleton, used);
    if (!merged.ok()) return merged.error();
    db->skeleton = merged.value();
  }
  int retargeted = 0;
  double scale_min = 1, scale_max = 1;
  std::set<int> other_subjects;
  for (size_t c = 0; c < n_res; ++c) {
    const core::Skeleton& s = resampled[c].skeleton();
    if (!in_structure[c]) {
      rep.rejected_clips.push_back(resampled_sources[c].name + ": a different skeleton than '" + ref_name + "' (" +
                                   std::to_string(s.num_joints()) + " joints, root '" + s.joint(0).name +
                                   "'; expected " + std::to_string(ref_skeleton->num_joints()) + " joints, root '" +
                                   ref_skeleton->joint(0).name + "', same names and parents)");
      continue;
    }
    if (!use[c]) {
      rep.rejected_clips.push_back(resampled_sources[c].name + ": same joints as '" + ref_name +
                                   "' but other offsets (another actor); merging subjects is off");
      continue;
    }
    double scale = 1;
    if (subject[c] != best_subject) {
      const double leg = LegLength(s);
      scale = leg > 0 && ref_leg > 0 ? ref_leg / leg : ref_skeleton->CharacteristicLength() / s.CharacteristicLength();
      ++retargeted;
      other_subjects.insert(subject[c]);
      scale_min = std::min(scale_min, scale);
      scale_max = std::max(scale_max, scale);
    }
    db->clips.push_back(Rebase(resampled[c], db->skeleton, scale));
    db->sources.push_back(std::move(resampled_sources[c]));
    resampled[c] = core::Motion();
  }
  resampled.clear();
  if (retargeted > 0)
    rep.notes.push_back("retargeted " + std::to_string(retargeted) + " clips of other actors (" +
                        std::to_string(other_subjects.size()) + " other skeletons with the same joints) onto the skeleton of '" +
                        ref_name + "': rotations kept, translations scaled by " + Fmt(scale_min, 3) + ".." +
                        Fmt(scale_max, 3));
  MG_RETURN_IF_ERROR(db->Finalize());
  rep.pieces = db->num_clips();
  rep.frames_in = db->num_frames();
  rep.num_joints = db->skeleton->num_joints();
  rep.body_length = db->skeleton->CharacteristicLength();
  stage.End();

  // --- Foot contacts -> per global frame mask (bit f = foot f planted).
  stage.Begin("contacts");
  std::vector<uint8_t> contact_mask;
  if (params.contacts) {
    auto feet = core::DetectFootJoints(*db->skeleton);
    if (!feet.ok()) {
      rep.notes.push_back("contacts: not used: " + feet.error().message);
    } else {
      contact_mask.assign(db->num_frames(), 0);
      for (int c = 0; c < db->num_clips(); ++c) {
        if (Cancelled(cancel)) return CancelledError();
        auto fc = core::DetectContacts(db->clips[c], feet.value());
        if (!fc.ok()) return MakeError(fc.error().code, "build: contacts of clip '" + db->sources[c].name + "': " +
                                                            fc.error().message);
        for (int f = 0; f < db->clips[c].num_frames(); ++f)
          contact_mask[db->clip_offset[c] + f] = static_cast<uint8_t>((fc->contact[0][f] ? 1 : 0) | (fc->contact[1][f] ? 2 : 0));
        stage.Progress(static_cast<double>(c + 1) / db->num_clips());
      }
    }
  }
  stage.End();

  // --- Candidate transitions.
  stage.Begin("transitions");
  TransitionFinderParams tp;
  tp.window_frames = k;
  tp.threshold = params.threshold;
  tp.require_contact_match = params.contacts && !contact_mask.empty();
  tp.contact_mask = std::move(contact_mask);
  tp.mode = FinderMode(params.mode);
  tp.dense_limit_frames = params.dense_limit_frames;
  tp.knn = params.knn;
  tp.image_size = params.image_size;
  tp.num_threads = HardwareThreads();
  tp.refine_auto_threshold = [&](const std::vector<Transition>& below_cap, const std::vector<float>& minimum_cost,
                                 double first_stage) {
    return ConnectivityThreshold(db, below_cap, minimum_cost, first_stage, k);
  };
  auto found = FindTransitions(*db, tp, [&](double f) { stage.Progress(f); }, cancel);
  if (!found.ok()) {
    if (found.error().code == ErrorCode::kCancelled) return found.error();
    return MakeError(found.error().code, "build: transitions: " + found.error().message);
  }
  TransitionFinderResult& tr = found.value();
  rep.mode_used = tr.mode_used;
  rep.pairs_evaluated = tr.pairs_evaluated;
  rep.threshold = tr.threshold_used;
  rep.threshold_units = tr.threshold_used_units;
  rep.threshold_mode = tr.threshold_mode;
  rep.local_minima = tr.local_minima;
  rep.dropped_by_contacts = tr.dropped_by_contacts;
  rep.candidate_transitions = static_cast<int>(tr.candidates.size());
  out.image = std::move(tr.image);
  stage.End();
  if (Cancelled(cancel)) return CancelledError();

  // --- Graph: Boost.Graph assembly, largest SCC, frozen CSR.
  stage.Begin("graph");
  GraphAssemblyOptions go;
  go.window_frames = k;
  auto graph = MotionGraph::Build(db, std::move(tr.candidates), go);
  if (!graph.ok()) {
    if (graph.error().code != ErrorCode::kUnsatisfiable) return graph.error();
    const double larger = std::min(10.0, std::max(rep.threshold * 1.5, rep.threshold + 0.01));
    return MakeError(ErrorCode::kUnsatisfiable,
                     "build: no usable strongly connected component: " + std::to_string(rep.candidate_transitions) +
                         " candidate transitions between " + std::to_string(rep.pieces) + " clips (" +
                         std::to_string(rep.frames_in) + " frames) at threshold " + Fmt(rep.threshold) +
                         " (" + rep.threshold_mode + "), none on a cycle; try a larger threshold, e.g. --threshold " +
                         Fmt(larger, 3) + (params.contacts ? ", or --no-contacts" : "") + ", or more clips");
  }
  out.graph = std::move(graph).value();
  const GraphStats& st = out.graph->stats();
  rep.transitions = st.transitions;
  rep.nodes = st.nodes;
  rep.edges = st.edges;
  rep.frames_kept = st.frames_kept;
  rep.clips_kept = st.clips_kept;
  rep.scc_share = st.scc_share;
  rep.frames_discarded = rep.frames_in - st.frames_kept;
  rep.clips_discarded = rep.pieces - st.clips_kept;
  stage.End();
  rep.total_seconds = Since(t_total);
  return out;
}

Result<std::vector<core::Motion>> LoadClips(const std::vector<std::filesystem::path>& files_or_dirs,
                                            std::vector<ClipSource>* sources) {
  std::vector<std::filesystem::path> files;
  for (const auto& p : files_or_dirs) {
    std::error_code ec;
    if (std::filesystem::is_directory(p, ec)) {
      std::vector<std::filesystem::path> in_dir;
      for (const auto& e : std::filesystem::directory_iterator(p, ec)) {
        std::string ext = e.path().extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
        if (ext == ".bvh" && !e.is_directory()) in_dir.push_back(e.path());
      }
      if (ec) return MakeError(ErrorCode::kIo, "bvh: " + p.string() + ": " + ec.message());
      std::sort(in_dir.begin(), in_dir.end());
      if (in_dir.empty()) return MakeError(ErrorCode::kNotFound, "bvh: " + p.string() + ": no .bvh files in the directory");
      files.insert(files.end(), in_dir.begin(), in_dir.end());
    } else if (std::filesystem::exists(p, ec)) {
      files.push_back(p);
    } else {
      return MakeError(ErrorCode::kNotFound, "bvh: " + p.string() + ": no such file or directory");
    }
  }
  if (files.empty()) return MakeError(ErrorCode::kNotFound, "bvh: no input files");

  // Parse on a few threads (files are independent); results keep the input order.
  std::vector<Result<core::Motion>> parsed(files.size(), Error{ErrorCode::kInternal, "not read"});
  std::vector<uint64_t> checksums(files.size(), 0);
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (size_t i; (i = next.fetch_add(1)) < files.size();) {
      auto text = core::ReadFileToString(files[i]);
      if (!text.ok()) {
        parsed[i] = MakeError(text.error().code, "bvh: " + text.error().message);
        continue;
      }
      checksums[i] = Fnv1a64(text.value());
      parsed[i] = core::ParseBvh(text.value(), files[i].filename().string());
    }
  };
  const int nt = std::min<int>(HardwareThreads(), static_cast<int>(files.size()));
  std::vector<std::thread> threads;
  for (int t = 1; t < nt; ++t) threads.emplace_back(worker);
  worker();
  for (auto& t : threads) t.join();

  std::vector<core::Motion> clips;
  std::vector<ClipSource> srcs;
  std::set<std::string> names;
  for (size_t i = 0; i < files.size(); ++i) {
    if (!parsed[i].ok()) return parsed[i].error();
    core::Motion m = std::move(parsed[i]).value();
    std::string name = files[i].stem().string();
    if (names.count(name)) name = files[i].parent_path().filename().string() + "/" + name;
    for (int n = 2; names.count(name); ++n) name = files[i].stem().string() + "@" + std::to_string(n);
    names.insert(name);
    m.set_name(name);
    ClipSource s;
    s.name = name;
    s.path = files[i].string();
    s.source_checksum = checksums[i];
    s.source_fps = m.num_frames() > 0 ? m.fps() : 0;
    clips.push_back(std::move(m));
    srcs.push_back(std::move(s));
  }
  if (sources) *sources = std::move(srcs);
  return clips;
}

Result<BuildOutput> BuildGraphFromFiles(const std::vector<std::filesystem::path>& files_or_dirs,
                                        const BuildParams& params, const BuildProgress& progress,
                                        const std::atomic<bool>* cancel) {
  MG_RETURN_IF_ERROR(ValidateBuildParams(params));
  const Clock::time_point t0 = Clock::now();
  if (progress) progress("load", 0);
  std::vector<ClipSource> sources;
  auto clips = LoadClips(files_or_dirs, &sources);
  if (!clips.ok()) return clips.error();
  if (progress) progress("load", 1);
  const double load_seconds = Since(t0);
  auto out = BuildGraph(std::move(clips).value(), std::move(sources), params, progress, cancel);
  if (!out.ok()) return out;
  out->report.stages.insert(out->report.stages.begin(), StageTime{"load", load_seconds});
  out->report.total_seconds += load_seconds;
  return out;
}

}  // namespace mg::graph
