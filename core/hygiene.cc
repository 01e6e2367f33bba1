#include "core/hygiene.h"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <numbers>

#include "core/kinematics.h"
#include "core/rotation.h"
#include "core/runs.h"
#include "core/travel.h"

namespace mg::core {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  return v[mid];
}

std::string FrameSpan(int first, int last) {
  return first == last ? "frame " + std::to_string(first)
                       : "frames " + std::to_string(first) + "-" + std::to_string(last);
}

bool SameFrame(const Motion& m, int a, int b, double length_tolerance) {
  for (int j = 0; j < m.num_joints(); ++j)
    if ((m.rotation(a, j).coeffs() - m.rotation(b, j).coeffs()).cwiseAbs().maxCoeff() > 1e-9) return false;
  for (int s = 0; s < m.num_slots(); ++s)
    if ((m.translation(a, s) - m.translation(b, s)).cwiseAbs().maxCoeff() > length_tolerance) return false;
  return true;
}

// Mean over joints with rotation channels of the rotation angle between frames a and b, radians.
double RotationChange(const Motion& m, const std::vector<int>& rotating, int a, int b) {
  if (rotating.empty()) return 0.0;
  double sum = 0.0;
  for (int j : rotating) sum += AngleBetween(m.rotation(a, j), m.rotation(b, j));
  return sum / static_cast<double>(rotating.size());
}

// Joints whose rotation changes at all in the clip: dead joints (uncaptured
// fingers) would only dilute the mean rotation change.
std::vector<int> RotatingJoints(const Motion& m) {
  const Skeleton& sk = m.skeleton();
  const int nf = m.num_frames();
  std::vector<int> rotating;
  for (int j = 0; j < sk.num_joints(); ++j) {
    if (!std::any_of(sk.joint(j).channels.begin(), sk.joint(j).channels.end(), IsRotation)) continue;
    for (int f = 1; f < nf; ++f)
      if ((m.rotation(f, j).coeffs() - m.rotation(0, j).coeffs()).cwiseAbs().maxCoeff() > 1e-9) {
        rotating.push_back(j);
        break;
      }
  }
  return rotating;
}

// Runs of repeated frames (repeat[f]: frame f equals frame f - 1; repeat[0] is 0).
void AddFrozenRuns(const std::vector<char>& repeat, std::vector<HygieneFinding>* findings) {
  for (const Run& r : RunsOfSet(repeat)) {
    const int first = r.begin - 1, last = r.end - 1;
    findings->push_back({HygieneKind::kFrozen, first, last,
                         FrameSpan(first, last) + ": " + std::to_string(last - first + 1) +
                             " identical frames (frozen capture)"});
  }
}

// Runs of zero frames (the travel joint, named `joint`, at the world origin).
void AddZeroRuns(const std::vector<char>& zero, const std::string& joint, std::vector<HygieneFinding>* findings) {
  for (const Run& r : RunsOfSet(zero))
    findings->push_back({HygieneKind::kZeroFrames, r.begin, r.end - 1,
                         FrameSpan(r.begin, r.end - 1) + ": " + joint +
                             " exactly at the world origin (frames written as zeros)"});
}

// The travel joint's world positions: frame f of GlobalPositions (frames x joints).
struct TravelPath {
  const std::vector<Eigen::Vector3d>& pos;
  int num_joints;
  int joint;
  const Eigen::Vector3d& at(int f) const { return pos[static_cast<size_t>(f) * num_joints + joint]; }
};

// Jumps of the travel joint: steps above the speed floor that stand out against the
// ordinary steps around them. Sets report->median_step.
void AddJumps(const Motion& m, const TravelPath& travel, const std::vector<char>& zero, const std::vector<char>& repeat,
              bool rest_pose, const HygieneOptions& opt, HygieneReport* report, std::vector<HygieneFinding>* findings) {
  const int nf = m.num_frames();
  if (nf < 2) return;
  const double body = m.skeleton().CharacteristicLength();
  auto step = [&](int f) { return (travel.at(f) - travel.at(f - 1)).norm(); };
  auto ordinary = [&](int f) { return !zero[f] && !zero[f - 1] && !(rest_pose && f == 1); };
  std::vector<double> steps;
  for (int f = 1; f < nf; ++f)
    if (ordinary(f) && !repeat[f]) steps.push_back(step(f));
  report->median_step = Median(steps);
  if (steps.size() < 3) return;
  const double min_step = opt.jump_body_lengths_per_s * body * m.frame_time();
  std::vector<double> near;
  for (int f = 1; f < nf; ++f) {
    if (!ordinary(f)) continue;
    const double s = step(f);
    if (s <= min_step) continue;
    // Typical step around f (the ordinary steps up to 3 frames either side):
    // a discontinuity stands out against its neighbours, while fast but
    // smooth motion (a leap) does not.
    near.clear();
    for (int g = std::max(1, f - 3); g <= std::min(nf - 1, f + 3); ++g)
      if (g != f && ordinary(g) && !repeat[g]) near.push_back(step(g));
    const double typical = near.empty() ? report->median_step : Median(near);
    if (s > opt.jump_factor * typical) {
      const double ratio = typical > 0 ? s / typical : 0.0;
      findings->push_back(
          {HygieneKind::kJump, f - 1, f,
           FrameSpan(f - 1, f) + ": " + m.skeleton().joint(travel.joint).name +
               fmt::format(" jumps {:.3g} units in one frame ({:.0f}x the typical step {:.3g}; {:.1f} body lengths/s)", s,
                           ratio, typical, s / m.frame_time() / body)});
    }
  }
}

}  // namespace

const char* HygieneKindName(HygieneKind kind) {
  switch (kind) {
    case HygieneKind::kRestPose: return "rest_pose";
    case HygieneKind::kZeroFrames: return "zero_frames";
    case HygieneKind::kFrozen: return "frozen";
    case HygieneKind::kJump: return "jump";
  }
  return "?";
}

HygieneReport AnalyzeClip(const Motion& m, const HygieneOptions& opt) {
  HygieneReport report;
  const int nf = m.num_frames();
  report.num_frames = nf;
  if (nf == 0 || m.num_joints() == 0) return report;
  const Skeleton& sk = m.skeleton();
  const double body = sk.CharacteristicLength();
  const double tol = 1e-9 * body;

  const std::vector<int> rotating = RotatingJoints(m);

  // Zero frames: the travel joint exactly at the world origin. That is what a frame
  // written as all zeros is in world terms, and unlike "every channel is 0" it reads the
  // same whatever the file's layout (joint orients baked into the rotations, a static
  // root, another up axis or unit). Frame 0 is left to the rest-pose rule below when it
  // is one (a converter's T-pose often sits at the origin too).
  const TravelFrame travel = EstimateTravelFrame({&m});
  report.travel_joint = travel.joint;
  const std::vector<Eigen::Vector3d> pos = GlobalPositions(m);
  const int nj = m.num_joints();
  const TravelPath path{pos, nj, travel.joint};
  auto travel_at = [&](int f) -> const Eigen::Vector3d& { return path.at(f); };
  std::vector<char> zero(nf, 0), repeat(nf, 0);
  for (int f = 0; f < nf; ++f) zero[f] = travel_at(f).norm() <= tol;
  for (int f = 1; f < nf; ++f) repeat[f] = !zero[f] && !zero[f - 1] && SameFrame(m, f - 1, f, tol);

  std::vector<HygieneFinding> findings;
  AddFrozenRuns(repeat, &findings);

  // Typical frame-to-frame rotation change, over transitions between good frames.
  std::vector<double> changes;
  for (int f = 2; f < nf; ++f)
    if (!zero[f] && !zero[f - 1] && !repeat[f]) changes.push_back(RotationChange(m, rotating, f - 1, f));
  const double median_change = Median(changes);
  report.median_rotation_change_deg = median_change * kRadToDeg;

  bool rest_pose = false;
  if (changes.size() >= 3) {
    int g = 1;
    while (g < nf && zero[g]) ++g;
    if (g < nf) {
      const double d = RotationChange(m, rotating, 0, g);
      // Isolated: the change right after it is ordinary (a converter's ramp-in
      // over several frames is motion, not an inserted pose).
      const double next = g + 1 < nf && !zero[g + 1] ? RotationChange(m, rotating, g, g + 1) : 0.0;
      if (d > opt.rest_pose_factor * std::max(median_change, next) && d * kRadToDeg > opt.rest_pose_min_deg) {
        rest_pose = true;
        zero[0] = 0;
        const double ratio = median_change > 0 ? d / median_change : 0.0;
        findings.push_back(
            {HygieneKind::kRestPose, 0, 0,
             "frame 0: synthetic rest/T-pose (mean joint rotation change to frame " + std::to_string(g) + ": " +
                 fmt::format("{:.1f} deg, {:.0f}x the clip's median {:.2f} deg)", d * kRadToDeg, ratio,
                             median_change * kRadToDeg)});
      }
    }
  }

  AddZeroRuns(zero, sk.joint(travel.joint).name, &findings);
  AddJumps(m, path, zero, repeat, rest_pose, opt, &report, &findings);

  std::stable_sort(findings.begin(), findings.end(), [](const HygieneFinding& a, const HygieneFinding& b) {
    return a.first_frame != b.first_frame ? a.first_frame < b.first_frame : a.last_frame < b.last_frame;
  });
  report.findings = std::move(findings);
  return report;
}

std::vector<FrameRange> CleanRanges(const Motion& m, const HygieneReport& report, int min_frames) {
  std::vector<FrameRange> out;
  const int nf = m.num_frames();
  if (nf == 0 || report.num_frames != nf) return out;
  std::vector<char> bad(nf, 0), cut_before(nf + 1, 0);
  for (const HygieneFinding& h : report.findings) {
    const int a = std::clamp(h.first_frame, 0, nf - 1), b = std::clamp(h.last_frame, 0, nf - 1);
    switch (h.kind) {
      case HygieneKind::kRestPose:
      case HygieneKind::kZeroFrames:
        for (int f = a; f <= b; ++f) bad[f] = 1;
        break;
      case HygieneKind::kFrozen:
        for (int f = a + 1; f <= b; ++f) bad[f] = 1;
        break;
      case HygieneKind::kJump:
        cut_before[b] = 1;
        break;
    }
  }
  int begin = -1;
  for (int f = 0; f <= nf; ++f) {
    const bool ends = f == nf || bad[f] || cut_before[f];
    if (begin >= 0 && ends) {
      if (f - begin >= std::max(1, min_frames)) out.push_back({begin, f});
      begin = -1;
    }
    if (f < nf && !bad[f] && begin < 0) begin = f;
  }
  return out;
}

std::vector<Motion> CleanClip(const Motion& m, const HygieneReport& report, int min_frames) {
  std::vector<Motion> out;
  for (const FrameRange& r : CleanRanges(m, report, min_frames)) {
    Motion piece = m.Slice(r.begin, r.end);
    piece.set_name(out.empty() ? m.name() : m.name() + "#" + std::to_string(out.size() + 1));
    out.push_back(std::move(piece));
  }
  return out;
}

}  // namespace mg::core
