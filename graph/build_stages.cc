#include "graph/build_stages.h"

#include "core/format.h"
#include "graph/canonical_clips.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <set>
#include <system_error>
#include <thread>
#include <utility>

#include "core/bone_alignment.h"
#include "core/bvh_reader.h"
#include "core/file_io.h"
#include "core/foot_contact.h"
#include "core/hygiene.h"
#include "core/time_warp.h"
#include "graph/graph_file.h"
#include "graph/mirrored_clips.h"
#include "graph/parallel.h"

namespace mg::graph {
namespace {

Error CancelledError() { return MakeError(ErrorCode::kCancelled, "build: cancelled"); }

int HardwareThreads() {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(std::min(n, 64u));
}

// Runs f(i) for i in [0, n) on up to HardwareThreads() threads (the caller's among
// them, graph/parallel.h); progress(fraction) is only called from the calling thread.
// Items are independent, so results (stored by index) do not depend on the thread
// count. Skips the items left once ctx is cancelled.
template <class F>
void ForEachItem(size_t n, const StageContext& ctx, const F& f, const std::function<void(double)>& progress) {
  std::atomic<size_t> done{0};
  ParallelFor(HardwareThreads(), n, 1, [&](const ParallelChunk& chunk) {
    for (size_t i = chunk.begin; i < chunk.end && !ctx.cancelled(); ++i) {
      f(i);
      const size_t d = done.fetch_add(1) + 1;
      if (chunk.on_caller && progress) progress(static_cast<double>(d) / n);
    }
  });
}

// Report sink for stages called without one.
BuildReport* Sink(BuildReport* report, BuildReport* local) { return report ? report : local; }

// ---------------------------------------------------------------- load

Result<std::vector<std::filesystem::path>> ListBvhFiles(const std::vector<std::filesystem::path>& files_or_dirs) {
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
  return files;
}

// ---------------------------------------------------------------- clean

bool Usable(const core::Motion& m) { return m.skeleton_ptr() && m.num_joints() > 0 && m.num_frames() >= 2; }

// Source records complete: one per clip, names and fps filled in.
Status CompleteSources(const std::vector<core::Motion>& clips, std::vector<ClipSource>* sources) {
  if (sources->empty()) sources->resize(clips.size());
  if (sources->size() != clips.size())
    return MakeError(ErrorCode::kInvalidArgument, "build: expected one source per clip (" +
                                                      std::to_string(clips.size()) + "), got " +
                                                      std::to_string(sources->size()));
  for (size_t c = 0; c < clips.size(); ++c) {
    ClipSource& s = (*sources)[c];
    if (s.name.empty()) s.name = clips[c].name().empty() ? "clip" + std::to_string(c) : clips[c].name();
    if (s.source_fps <= 0 && clips[c].num_frames() > 0) s.source_fps = clips[c].fps();
  }
  return Status::Ok();
}

// The clean pieces of one clip (appended to `out`; the last one takes m's frames), its
// findings in `rep`.
void CleanOneClip(core::Motion&& m, const ClipSource& src, const core::HygieneReport& hy,
                  const BuildParams& params, BuildReport* rep, ClipSet* out) {
  rep->source_frames_in += m.num_frames();
  if (!Usable(m)) {
    rep->rejected_clips.push_back(src.name + ": " + std::to_string(m.num_frames()) + " frames, expected at least 2");
    rep->hygiene_frames_dropped += m.num_frames();
    return;
  }
  // Shortest piece worth keeping, in this clip's own frames.
  const int min_source_frames =
      std::max(2, static_cast<int>(std::ceil(params.min_clip_frames_used() * m.fps() / params.fps - 1e-9)));
  if (!hy.clean()) ++rep->hygiene_clips_flagged;
  for (const core::HygieneFinding& f : hy.findings)
    rep->hygiene_findings.push_back(src.name + ": " + core::HygieneKindName(f.kind) + ": " + f.description);
  std::vector<core::FrameRange> ranges;
  if (params.trim_hygiene) {
    ranges = core::CleanRanges(m, hy, min_source_frames);
  } else if (m.num_frames() >= min_source_frames) {
    ranges.push_back({0, m.num_frames()});
  }
  const int num_frames = m.num_frames();
  int kept = 0;
  for (size_t r = 0; r < ranges.size(); ++r) {
    ClipSource ps = src;
    ps.name = r == 0 ? src.name : src.name + "#" + std::to_string(r + 1);
    ps.source_first_frame = src.source_first_frame + ranges[r].begin;
    ps.source_frames = ranges[r].end - ranges[r].begin;
    core::Motion piece = r + 1 < ranges.size() ? m.Slice(ranges[r].begin, ranges[r].end)
                                               : std::move(m).Slice(ranges[r].begin, ranges[r].end);
    piece.set_name(ps.name);
    kept += piece.num_frames();
    out->clips.push_back(std::move(piece));
    out->sources.push_back(std::move(ps));
  }
  rep->hygiene_frames_dropped += num_frames - kept;
  if (ranges.empty())
    rep->rejected_clips.push_back(src.name + ": no clean piece of at least " + std::to_string(min_source_frames) +
                                  " frames (" + std::to_string(num_frames) + " frames, " +
                                  std::to_string(hy.findings.size()) + " hygiene findings)");
}

// ---------------------------------------------------------------- database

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
  if (const core::BodyFacts* body = reference->body())
    return core::SkeletonPtr(std::make_shared<const core::Skeleton>(sk->WithBody(*body)));
  return core::SkeletonPtr(std::make_shared<const core::Skeleton>(std::move(sk).value()));
}

// Per joint j, the constant rotation D_j from `target`'s local frame of j to `source`'s
// that makes j's bones point the same way: D_j t ~ s for each child bone (the child's
// OFFSET, or its End Site) t of the target and s of the source, fitted over j's bones
// (Kabsch on the unit directions, weighted by length) or, for a single bone or bones
// in a line, the smallest rotation taking one onto the other. Identity where the bones
// already point the same way (the same actor, or clips whose joint frames agree) and
// where j has no bone. Layouts whose joint frames differ from clip to clip (joint
// orients baked into the rotations, bones along local X) thus retarget the same as
// layouts whose frames agree: the bones are matched, not the rotation values.
std::vector<Eigen::Quaterniond> JointAlignment(const core::Skeleton& source, const core::Skeleton& target) {
  const int nj = target.num_joints();
  std::vector<Eigen::Quaterniond> d(nj, Eigen::Quaterniond::Identity());
  const double tiny = 1e-9 * std::max(source.CharacteristicLength(), target.CharacteristicLength());
  std::vector<std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>> bones(nj);  // (target, source)
  for (int c = 1; c < nj; ++c)
    if (target.translation_slot(c) < 0 && source.translation_slot(c) < 0)
      bones[target.parent(c)].emplace_back(target.joint(c).offset, source.joint(c).offset);
  for (int j = 0; j < nj; ++j)
    if (target.joint(j).end_site && source.joint(j).end_site)
      bones[j].emplace_back(*target.joint(j).end_site, *source.joint(j).end_site);
  // D_j t = s for each (target, source) bone of j.
  for (int j = 0; j < nj; ++j) d[j] = core::AlignBones(bones[j], tiny);
  return d;
}

// The same motion on `target` (same joints): each joint's rotation re-expressed through
// JointAlignment (so the target's bones point where the source's do; rotations copied
// when the frames agree), every translation slot of `target` filled with the source's
// local translation of that joint (in the target parent's frame) times `scale`.
core::Motion Rebase(const core::Motion& m, const core::SkeletonPtr& target, double scale) {
  if (m.skeleton_ptr() == target && scale == 1) return m;
  core::Motion out(target, m.frame_time(), m.num_frames());
  out.set_name(m.name());
  const int num_joints = m.num_joints();
  const std::vector<Eigen::Quaterniond> d = JointAlignment(m.skeleton(), *target);
  auto parent_inv = [&](int j) {
    const int p = target->parent(j);
    return p < 0 ? Eigen::Quaterniond::Identity() : d[p].conjugate();
  };
  std::vector<uint8_t> aligned(num_joints, 0);  // D_j or D_parent is not the identity
  for (int j = 0; j < num_joints; ++j) {
    const int p = target->parent(j);
    aligned[j] = d[j].coeffs() != Eigen::Quaterniond::Identity().coeffs() ||
                 (p >= 0 && d[p].coeffs() != Eigen::Quaterniond::Identity().coeffs());
  }
  const auto& target_slots = target->translated_joints();
  for (int f = 0; f < m.num_frames(); ++f) {
    // R'_j = D_parent^-1 R_j D_j: world frames O'_j = O_j D_j.
    for (int j = 0; j < num_joints; ++j)
      out.rotation(f, j) = aligned[j] ? (parent_inv(j) * m.rotation(f, j) * d[j]).normalized() : m.rotation(f, j);
    for (size_t s = 0; s < target_slots.size(); ++s) {
      // A joint without position channels in the source keeps the target's offset.
      const int joint = target_slots[s];
      const bool has = m.skeleton().translation_slot(joint) >= 0;
      const Eigen::Vector3d t = scale * m.LocalTranslation(f, joint);
      out.translation(f, static_cast<int>(s)) = has ? (aligned[joint] ? Eigen::Vector3d(parent_inv(joint) * t) : t)
                                                    : target->joint(joint).offset;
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

// The leg length that sets how high the root travels, so translations of another actor
// scale by the ratio of these (file units): the summed bone lengths from the root down
// the longer leg to its lowest foot joint (and its toe End Site when that touches the
// floor), whatever the pose. Feet from the skeleton's BodyFacts (read from the frames);
// without them, the rest-pose height of the root above its lowest point.
// `feet_of` gives the feet (same joint structure), default `s` itself.
double LegLength(const core::Skeleton& s, const core::Skeleton* feet_of = nullptr) {
  if (const core::BodyFacts* body = (feet_of ? feet_of : &s)->body(); body && body->feet) {
    double longest = 0;
    for (const core::Foot& foot : body->feet->feet) {
      double sum = 0;
      for (int j = foot.toe(); j > 0; j = s.parent(j)) sum += s.joint(j).offset.norm();
      if (foot.toe_end_site && s.joint(foot.toe()).end_site) sum += s.joint(foot.toe()).end_site->norm();
      longest = std::max(longest, sum);
    }
    if (longest > 0) return longest;
  }
  const std::vector<Eigen::Vector3d> rest = s.RestPositions();
  double low = rest[0].y();
  for (int j = 0; j < s.num_joints(); ++j) {
    low = std::min(low, rest[j].y());
    if (s.joint(j).end_site) low = std::min(low, rest[j].y() + s.joint(j).end_site->y());
  }
  return rest[0].y() - low;
}

// Groups the included clips by `same` skeleton (the first clip of a group stands for
// it); returns the group with the most frames and its first clip. group[c] = -1 for
// excluded clips.
template <class Same>
std::pair<int, int> GroupBy(const std::vector<core::Motion>& clips, const Same& same,
                            const std::vector<uint8_t>& include, std::vector<int>* group) {
  std::vector<int> reps;
  std::vector<long long> frames;
  group->assign(clips.size(), -1);
  for (size_t c = 0; c < clips.size(); ++c) {
    if (!include[c]) continue;
    for (size_t g = 0; g < reps.size() && (*group)[c] < 0; ++g)
      if (clips[c].skeleton_ptr() == clips[reps[g]].skeleton_ptr() ||
          same(clips[c].skeleton(), clips[reps[g]].skeleton()))
        (*group)[c] = static_cast<int>(g);
    if ((*group)[c] < 0) {
      (*group)[c] = static_cast<int>(reps.size());
      reps.push_back(static_cast<int>(c));
      frames.push_back(0);
    }
    frames[(*group)[c]] += clips[c].num_frames();
  }
  const int best = static_cast<int>(std::max_element(frames.begin(), frames.end()) - frames.begin());
  return {best, reps[best]};
}

// Which clips share the winning structure, which the winning subject, and the
// reference clip (see DatabaseStage).
struct SkeletonChoice {
  std::vector<uint8_t> in_structure;  // same joints as the reference
  std::vector<int> subject;           // subject group per clip (-1 outside the structure)
  int best_subject = 0;
  int reference = 0;                  // clip giving the reference skeleton
};

// One actor: the same structure and the same bone lengths (OFFSET lengths of joints
// without position channels, End Site lengths) within 1e-6 body lengths. Lengths, not
// OFFSET vectors: files that orient their joint frames differently (joint orients
// baked into the rotations, or a rest pose taken from another frame) are still one
// actor; JointAlignment then maps between their frames exactly.
bool SameBoneLengths(const core::Skeleton& a, const core::Skeleton& b) {
  if (!SameStructure(a, b)) return false;
  const double tol = 1e-6 * std::max(a.CharacteristicLength(), b.CharacteristicLength());
  for (int j = 0; j < a.num_joints(); ++j) {
    const bool translated = a.translation_slot(j) >= 0 || b.translation_slot(j) >= 0;
    if (!translated && std::abs(a.joint(j).offset.norm() - b.joint(j).offset.norm()) > tol) return false;
    if (a.joint(j).end_site.has_value() != b.joint(j).end_site.has_value()) return false;
    if (a.joint(j).end_site && std::abs(a.joint(j).end_site->norm() - b.joint(j).end_site->norm()) > tol) return false;
  }
  return true;
}

SkeletonChoice ChooseSkeleton(const std::vector<core::Motion>& clips) {
  const size_t n = clips.size();
  SkeletonChoice ch;
  std::vector<int> structure;
  const int best_structure =
      GroupBy(clips, SameStructure, std::vector<uint8_t>(n, 1), &structure).first;
  ch.in_structure.resize(n);
  for (size_t c = 0; c < n; ++c) ch.in_structure[c] = structure[c] == best_structure;
  const auto [best_subject, subject_rep] = GroupBy(clips, SameBoneLengths, ch.in_structure, &ch.subject);
  ch.best_subject = best_subject;
  ch.reference = subject_rep;
  return ch;
}

// Moves the chosen clips into `db` on db->skeleton (retargeting other subjects), and
// reports the rejected ones.
void FillDatabase(ClipSet& in, const SkeletonChoice& ch, const BuildParams& params, const core::SkeletonPtr& ref,
                  const std::string& ref_name, MotionDatabase* db, BuildReport* rep) {
  const double ref_leg = LegLength(*ref);
  int retargeted = 0;
  double scale_min = 1, scale_max = 1;
  std::set<int> other_subjects;
  for (size_t c = 0; c < in.clips.size(); ++c) {
    const core::Skeleton& s = in.clips[c].skeleton();
    if (!ch.in_structure[c]) {
      rep->rejected_clips.push_back(in.sources[c].name + ": a different skeleton than '" + ref_name + "' (" +
                                    std::to_string(s.num_joints()) + " joints, root '" + s.joint(0).name +
                                    "'; expected " + std::to_string(ref->num_joints()) + " joints, root '" +
                                    ref->joint(0).name + "', same names and parents)");
      continue;
    }
    if (ch.subject[c] != ch.best_subject && !params.merge_subjects) {
      rep->rejected_clips.push_back(in.sources[c].name + ": same joints as '" + ref_name +
                                    "' but other offsets (another actor); merging subjects is off");
      continue;
    }
    double scale = 1;
    if (ch.subject[c] != ch.best_subject) {
      const double leg = LegLength(s);
      scale = leg > 0 && ref_leg > 0 ? ref_leg / leg : ref->CharacteristicLength() / s.CharacteristicLength();
      ++retargeted;
      other_subjects.insert(ch.subject[c]);
      scale_min = std::min(scale_min, scale);
      scale_max = std::max(scale_max, scale);
    }
    db->clips.push_back(Rebase(in.clips[c], db->skeleton, scale));
    db->sources.push_back(std::move(in.sources[c]));
    in.clips[c] = core::Motion();
  }
  if (retargeted > 0)
    rep->notes.push_back("retargeted " + std::to_string(retargeted) + " clips of other actors (" +
                         std::to_string(other_subjects.size()) +
                         " other skeletons with the same joints) onto the skeleton of '" + ref_name +
                         "': bones aligned (graph/build_stages.cc JointAlignment), translations scaled by " + core::General(scale_min, 3) + ".." + core::General(scale_max, 3));
}

TransitionFinderParams::Mode FinderMode(BuildMode m) {
  switch (m) {
    case BuildMode::kDense: return TransitionFinderParams::Mode::kDense;
    case BuildMode::kCandidates: return TransitionFinderParams::Mode::kCandidates;
    case BuildMode::kAuto: break;
  }
  return TransitionFinderParams::Mode::kAuto;
}

}  // namespace

core::Motion RetargetOnto(const core::Motion& m, const core::SkeletonPtr& target) {
  if (m.skeleton_ptr() == target) return m;
  const double ref_leg = LegLength(*target), leg = LegLength(m.skeleton(), target.get());
  const double scale = leg > 0 && ref_leg > 0 ? ref_leg / leg : 1.0;
  return Rebase(m, target, scale);
}

const char* BuildStageName(BuildStage stage) {
  for (const BuildStageInfo& s : kBuildStages)
    if (s.stage == stage) return s.name;
  return "?";
}

void StageContext::Progress(double fraction) const {
  if (progress) progress(std::clamp(fraction, 0.0, 1.0));
}

Result<ClipSet> LoadStage(const std::vector<std::filesystem::path>& files_or_dirs) {
  auto listed = ListBvhFiles(files_or_dirs);
  if (!listed.ok()) return listed.error();
  const std::vector<std::filesystem::path>& files = listed.value();

  // Parse on a few threads (files are independent); results keep the input order. A
  // large file's rows are parsed in pieces on the same threads too (the same values;
  // one large file would otherwise be the stage's floor, on one thread).
  core::BvhReadOptions read;
  read.motion_chunk_bytes = size_t{256} << 10;
  read.run_tasks = [](size_t n, const std::function<void(size_t)>& task) {
    NestedParallelFor(HardwareThreads(), n, 1, [&](const ParallelChunk& chunk) {
      for (size_t i = chunk.begin; i < chunk.end; ++i) task(i);
    });
  };
  std::vector<Result<core::Motion>> parsed(files.size(), MakeError(ErrorCode::kInternal, "not read"));
  std::vector<uint64_t> checksums(files.size(), 0);
  ForEachItem(
      files.size(), StageContext{},
      [&](size_t i) {
        auto text = core::ReadFileToString(files[i]);
        if (!text.ok()) {
          parsed[i] = MakeError(text.error().code, "bvh: " + text.error().message);
          return;
        }
        const std::string& bytes = text.value();
        auto checksum = [&] { checksums[i] = Fnv1a64(bytes); };
        auto parse = [&] { parsed[i] = core::ParseBvh(bytes, files[i].filename().string(), read); };
        if (bytes.size() <= read.motion_chunk_bytes) {
          checksum();
          parse();
          return;
        }
        // A large file's checksum (a serial chain, ~1 ns a byte) beside its parse.
        NestedParallelFor(HardwareThreads(), 2, 1, [&](const ParallelChunk& chunk) {
          for (size_t k = chunk.begin; k < chunk.end; ++k) {
            if (k == 0) {
              checksum();
            } else {
              parse();
            }
          }
        });
      },
      nullptr);

  ClipSet out;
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
    out.clips.push_back(std::move(m));
    out.sources.push_back(std::move(s));
  }
  return out;
}

Result<ClipSet> CleanStage(ClipSet input, const BuildParams& params, BuildReport* report, const StageContext& ctx) {
  BuildReport local;
  BuildReport* rep = Sink(report, &local);
  if (input.clips.empty()) return MakeError(ErrorCode::kInvalidArgument, "build: no clips");
  MG_RETURN_IF_ERROR(CompleteSources(input.clips, &input.sources));
  std::vector<core::Motion>& clips = input.clips;
  rep->clips_in = static_cast<int>(clips.size());
  auto canonical = CanonicalizeClips(&clips, params.up_axis);
  if (!canonical.ok()) return canonical.error();
  for (const std::string& note : canonical->notes) rep->notes.push_back(note);
  std::vector<core::HygieneReport> hygiene(clips.size());
  ForEachItem(
      clips.size(), ctx, [&](size_t c) { if (Usable(clips[c])) hygiene[c] = core::AnalyzeClip(clips[c]); },
      [&](double f) { ctx.Progress(0.9 * f); });
  ClipSet pieces;
  for (size_t c = 0; c < clips.size(); ++c) {
    if (ctx.cancelled()) return CancelledError();
    CleanOneClip(std::move(clips[c]), input.sources[c], hygiene[c], params, rep, &pieces);
    clips[c] = core::Motion();  // the pieces hold its frames: keep peak memory near one copy of the input
  }
  return pieces;
}

Result<ClipSet> ResampleStage(ClipSet pieces, const BuildParams& params, BuildReport* report,
                              const StageContext& ctx) {
  BuildReport local;
  BuildReport* rep = Sink(report, &local);
  const int min_frames = params.min_clip_frames_used();
  std::vector<Status> status(pieces.clips.size());
  ForEachItem(
      pieces.clips.size(), ctx,
      [&](size_t p) {
        core::Motion& m = pieces.clips[p];
        if (std::abs(m.frame_time() * params.fps - 1) <= 1e-9) return;
        auto r = core::Resample(m, params.fps);
        if (!r.ok()) {
          status[p] = r.error();
          return;
        }
        m = std::move(r).value();
        m.set_frame_time(1.0 / params.fps);
        m.set_name(pieces.sources[p].name);
      },
      [&](double f) { ctx.Progress(f); });
  if (ctx.cancelled()) return CancelledError();
  ClipSet out;
  for (size_t p = 0; p < pieces.clips.size(); ++p) {
    core::Motion& m = pieces.clips[p];
    if (!status[p].ok())
      return MakeError(status[p].error().code,
                       "build: clip '" + pieces.sources[p].name + "': " + status[p].error().message);
    if (m.num_frames() < min_frames) {
      rep->rejected_clips.push_back(pieces.sources[p].name + ": " + std::to_string(m.num_frames()) + " frames at " +
                                    core::General(params.fps, 4) + " fps, expected at least " + std::to_string(min_frames));
      continue;
    }
    out.clips.push_back(std::move(m));
    out.sources.push_back(std::move(pieces.sources[p]));
  }
  return out;
}

Result<std::shared_ptr<MotionDatabase>> DatabaseStage(ClipSet in, const BuildParams& params, BuildReport* report,
                                                      const StageContext& ctx) {
  BuildReport local;
  BuildReport* rep = Sink(report, &local);
  rep->fps = params.fps;
  rep->window_frames = params.window_frames();
  if (in.clips.empty())
    return MakeError(ErrorCode::kInvalidArgument,
                     "build: no usable clip: " +
                         (rep->rejected_clips.empty() ? std::string("all clips were empty")
                                                      : std::to_string(rep->rejected_clips.size()) +
                                                            " rejected, first: " + rep->rejected_clips.front()));
  MG_RETURN_IF_ERROR(CompleteSources(in.clips, &in.sources));
  if (ctx.cancelled()) return CancelledError();
  const SkeletonChoice choice = ChooseSkeleton(in.clips);
  // Copies: the entries are moved out below.
  const core::SkeletonPtr ref_skeleton = in.clips[choice.reference].skeleton_ptr();
  const std::string ref_name = in.sources[choice.reference].name;
  auto db = std::make_shared<MotionDatabase>();
  db->frame_time = 1.0 / params.fps;
  {
    std::vector<const core::Motion*> used;
    for (size_t c = 0; c < in.clips.size(); ++c)
      if (choice.in_structure[c] && (choice.subject[c] == choice.best_subject || params.merge_subjects))
        used.push_back(&in.clips[c]);
    auto merged = MergedSkeleton(ref_skeleton, used);
    if (!merged.ok()) return merged.error();
    db->skeleton = merged.value();
  }
  FillDatabase(in, choice, params, ref_skeleton, ref_name, db.get(), rep);
  if (params.mirror) AddMirroredClips(db.get(), rep);
  db->layout = OutputLayout(db->skeleton);
  MG_RETURN_IF_ERROR(db->Finalize());
  rep->pieces = db->num_clips();
  rep->frames_in = db->num_frames();
  rep->num_joints = db->skeleton->num_joints();
  rep->body_length = db->skeleton->CharacteristicLength();
  if (const core::BodyFacts* body = db->skeleton->body()) {
    rep->units_per_metre = body->units_per_metre;
    rep->up_axis = body->up_axis;
  }
  ctx.Progress(1);
  return db;
}

Result<ContactMask> ContactsStage(const MotionDatabase& db, const BuildParams& params, BuildReport* report,
                                  const StageContext& ctx) {
  BuildReport local;
  BuildReport* rep = Sink(report, &local);
  ContactMask mask;
  if (!params.contacts) return mask;
  auto feet = core::DetectFootJoints(*db.skeleton);
  if (!feet.ok()) {
    rep->notes.push_back("contacts: not used: " + feet.error().message);
    return mask;
  }
  mask.assign(db.num_frames(), 0);
  for (int c = 0; c < db.num_clips(); ++c) {
    if (ctx.cancelled()) return CancelledError();
    auto fc = core::DetectContacts(db.clips[c], feet.value());
    if (!fc.ok())
      return MakeError(fc.error().code, "build: contacts of clip '" + db.sources[c].name + "': " + fc.error().message);
    for (int f = 0; f < db.clips[c].num_frames(); ++f)
      mask[db.clip_offset[c] + f] = static_cast<uint8_t>((fc->contact[0][f] ? 1 : 0) | (fc->contact[1][f] ? 2 : 0));
    ctx.Progress(static_cast<double>(c + 1) / db.num_clips());
  }
  return mask;
}

Status ConnectivityStage(const std::shared_ptr<const MotionDatabase>& db, const BuildParams& params,
                         TransitionFinderResult* found) {
  if (!found->below_cap) return Status::Ok();
  const BelowCapTransitions& pool = *found->below_cap;
  return ApplySecondThreshold(found, ConnectivityThreshold(db, pool.transitions, pool.minimum_cost, found->threshold_used,
                                                    params.window_frames(), params.connectivity, pool.cap));
}

TransitionFinderParams TransitionParamsFor(ContactMask contacts, const BuildParams& params) {
  const int k = params.window_frames();
  TransitionFinderParams tp;
  tp.window_frames = k;
  tp.threshold = params.threshold;
  tp.require_contact_match = params.contacts && !contacts.empty();
  tp.contact_mask = std::move(contacts);
  tp.mode = FinderMode(params.mode);
  tp.dense_limit_frames = params.dense_limit_frames;
  tp.knn = params.knn;
  tp.image_size = params.image_size;
  tp.max_blend_scale = params.max_blend_scale;
  tp.num_threads = HardwareThreads();
  tp.keep_below_cap = true;  // for ConnectivityStage
  return tp;
}

namespace {

// A transition finder error as the Transitions stage's: "build: " before the finder's
// "transitions: ..." (every finder error reads so); cancellation as it is.
Error TransitionsError(const Error& e) {
  if (e.code == ErrorCode::kCancelled) return e;
  return MakeError(e.code, "build: " + e.message);
}

// The report's transition fields.
void ReportTransitions(const TransitionFinderResult& tr, BuildReport* report) {
  if (!report) return;
  report->mode_used = tr.mode_used;
  report->pairs_evaluated = tr.pairs_evaluated;
  report->threshold = tr.threshold_used;
  report->threshold_units = tr.threshold_used_units;
  report->threshold_mode = tr.threshold_mode;
  report->local_minima = tr.local_minima;
  report->dropped_by_contacts = tr.dropped_by_contacts;
  report->dropped_no_blend_room = tr.dropped_no_blend_room;
  report->candidate_transitions = static_cast<int>(tr.candidates.size());
}

// The finder's result (errors as TransitionsError), its automatic threshold's second
// stage (ConnectivityStage), the report.
Result<TransitionFinderResult> Finished(const std::shared_ptr<const MotionDatabase>& db, const BuildParams& params,
                                        Result<TransitionFinderResult> found, BuildReport* report) {
  if (!found.ok()) return TransitionsError(found.error());
  if (Status st = ConnectivityStage(db, params, &found.value()); !st.ok()) return TransitionsError(st.error());
  ReportTransitions(found.value(), report);
  return found;
}

std::function<void(double)> ProgressOf(const StageContext& ctx) {
  if (!ctx.progress) return nullptr;
  return [&ctx](double f) { ctx.Progress(f); };
}

}  // namespace

Result<TransitionMinima> TransitionBlockStage(const std::shared_ptr<const MotionDatabase>& db, ContactMask contacts,
                                              const BuildParams& params, const MinimaShard& shard,
                                              const StageContext& ctx) {
  const TransitionFinderParams tp = TransitionParamsFor(std::move(contacts), params);
  auto block = FindTransitionMinima(*db, tp, shard, ProgressOf(ctx), ctx.cancel);
  if (!block.ok()) return TransitionsError(block.error());
  return block;
}

Result<TransitionFinderResult> MergeTransitionsStage(const std::shared_ptr<const MotionDatabase>& db,
                                                     ContactMask contacts, const BuildParams& params,
                                                     std::vector<TransitionMinima> blocks, BuildReport* report,
                                                     const StageContext& ctx) {
  const TransitionFinderParams tp = TransitionParamsFor(std::move(contacts), params);
  return Finished(db, params, SelectTransitions(*db, tp, std::move(blocks), ProgressOf(ctx)), report);
}

Result<TransitionFinderResult> TransitionsStage(const std::shared_ptr<const MotionDatabase>& db, ContactMask contacts,
                                                const BuildParams& params, BuildReport* report,
                                                const StageContext& ctx) {
  const TransitionFinderParams tp = TransitionParamsFor(std::move(contacts), params);
  return Finished(db, params, FindTransitions(*db, tp, ProgressOf(ctx), ctx.cancel), report);
}

Result<MotionGraphPtr> GraphStage(const std::shared_ptr<const MotionDatabase>& db, std::vector<Transition> candidates,
                                  const BuildParams& params, BuildReport* report) {
  BuildReport local;
  BuildReport* rep = Sink(report, &local);
  GraphAssemblyOptions go;
  go.window_frames = params.window_frames();
  const int num_candidates = static_cast<int>(candidates.size());
  auto graph = MotionGraph::Build(db, std::move(candidates), go);
  if (!graph.ok()) {
    if (graph.error().code != ErrorCode::kUnsatisfiable) return graph.error();
    const double larger = std::min(10.0, std::max(rep->threshold * 1.5, rep->threshold + 0.01));
    return MakeError(ErrorCode::kUnsatisfiable,
                     "build: no usable strongly connected component: " + std::to_string(num_candidates) +
                         " candidate transitions between " + std::to_string(db->num_clips()) + " clips (" +
                         std::to_string(db->num_frames()) + " frames) at threshold " + core::General(rep->threshold, 4) + " (" +
                         rep->threshold_mode + "), none on a cycle; try a larger threshold, e.g. --threshold " +
                         core::General(larger, 3) + (params.contacts ? ", or --no-contacts" : "") + ", or more clips");
  }
  const GraphStats& st = graph.value()->stats();
  rep->transitions = st.transitions;
  rep->nodes = st.nodes;
  rep->edges = st.edges;
  rep->frames_kept = st.frames_kept;
  rep->clips_kept = st.clips_kept;
  rep->scc_share = st.scc_share;
  rep->mirror_transitions = CountMirrorTransitions(*graph.value(), rep->mirrored_clips);
  rep->frames_discarded = db->num_frames() - st.frames_kept;
  rep->clips_discarded = db->num_clips() - st.clips_kept;
  return graph;
}

Status SaveStage(const MotionGraph& graph, const BuildParams& params, const BuildReport& report,
                 const std::filesystem::path& path) {
  return SaveGraph(graph, params, report, path);
}

Result<std::shared_ptr<MotionDatabase>> DatabaseFromClips(ClipSet clips, const BuildParams& params,
                                                          BuildReport* report) {
  MG_RETURN_IF_ERROR(ValidateBuildParams(params));
  auto pieces = CleanStage(std::move(clips), params, report);
  if (!pieces.ok()) return pieces.error();
  auto resampled = ResampleStage(std::move(pieces).value(), params, report);
  if (!resampled.ok()) return resampled.error();
  return DatabaseStage(std::move(resampled).value(), params, report);
}

Result<std::shared_ptr<MotionDatabase>> DatabaseFromFiles(const std::vector<std::filesystem::path>& files_or_dirs,
                                                          const BuildParams& params, BuildReport* report) {
  auto loaded = LoadStage(files_or_dirs);
  if (!loaded.ok()) return loaded.error();
  return DatabaseFromClips(std::move(loaded).value(), params, report);
}

AutoThreshold ConnectivityThreshold(const std::shared_ptr<const MotionDatabase>& database,
                                    const std::vector<Transition>& candidates, const std::vector<float>& minimum_cost,
                                    double first_stage, int window_frames, double share, double cap) {
  // Thresholds worth trying: just above each distinct minimum cost >= first_stage
  // (the set kept at c is {minimum_cost < c}), in increasing order.
  std::vector<float> levels;
  for (float c : minimum_cost)
    if (c >= first_stage && c < cap) levels.push_back(c);
  std::sort(levels.begin(), levels.end());
  levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
  auto above = [](float c) { return static_cast<double>(std::nextafter(c, std::numeric_limits<float>::infinity())); };
  GraphAssemblyOptions go;
  go.window_frames = window_frames;
  int builds = 0;
  // A trial graph: only the share its largest SCC keeps (no edges, samples, tables).
  auto share_at = [&](double t) {
    std::vector<Transition> subset;
    for (size_t i = 0; i < candidates.size(); ++i)
      if (minimum_cost[i] < t) subset.push_back(candidates[i]);
    ++builds;
    return MotionGraph::SccShareOf(*database, std::move(subset), go);
  };
  AutoThreshold out;
  const double s0 = share_at(first_stage);
  if (s0 >= share) {
    out.threshold = first_stage;
    out.description = "largest SCC " + core::General(100 * s0, 3) + " % of the frames >= " + core::General(100 * share, 3) +
                      " %: kept";
    return out;
  }
  const double s_max = levels.empty() ? s0 : share_at(above(levels.back()));
  // The share to reach: share, or when even every transition below the cap
  // does not give that, the most the cap gives (with as few costly transitions as
  // give it).
  const bool reachable = s_max >= share;
  const double target = reachable ? share : s_max;
  if (levels.empty() || s0 >= target) {
    out.threshold = first_stage;
    out.description = "largest SCC " + core::General(100 * s0, 3) + " % of the frames, no larger with more transitions: kept";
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
  // Just above levels[hi] would leave the next costs on a knife edge of the kernel's
  // rounding: clear of them, among the next few (transition_finder.h).
  out.threshold = ThresholdClearOfCosts(levels, above(levels[hi]), 0, kThresholdGapWindow, cap);
  const long added = std::lower_bound(levels.begin(), levels.end(), out.threshold) - levels.begin() - 1 - static_cast<long>(hi);
  if (reachable) {
    out.description = "largest SCC " + core::General(100 * s0, 3) + " % of the frames < " + core::General(100 * share, 3) +
                      " %: raised to " + core::General(out.threshold, 4) + " (smallest with >= " + core::General(100 * share, 3) +
                      " %: " + core::General(100 * s_hi, 3) + " %, and the next " + std::to_string(added) +
                      " costs up to a gap clear of them; " + std::to_string(builds) + " trial graphs)";
  } else {
    out.description = "largest SCC " + core::General(100 * s0, 3) + " % of the frames; at most " + core::General(100 * s_max, 3) +
                      " % (< " + core::General(100 * share, 3) + " %) with every transition below the cap " +
                      core::General(cap, 4) + ": raised to " + core::General(out.threshold, 4) + ", the smallest that gives it, and the next " +
                      std::to_string(added) + " costs up to a gap clear of them (" +
                      std::to_string(builds) + " trial graphs)";
  }
  return out;
}

}  // namespace mg::graph
