#include "core/stitching.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/posture.h"

namespace mg::core {

double TransitionLinear(double u) { return 1.0 - std::clamp(u, 0.0, 1.0); }

double TransitionSmoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return 2.0 * u * u * u - 3.0 * u * u + 1.0;
}

double KovarAlpha(int p, int k) {
  if (k <= 0) return 0.0;
  return TransitionSmoothstep(static_cast<double>(p + 1) / k);
}

Status AppendStitched(Motion* out, const Motion& m2, double tr, const TransitionFunction& s) {
  if (m2.num_joints() == 0 || m2.num_frames() == 0)
    return MakeError(ErrorCode::kInvalidArgument, "stitch: clip '" + m2.name() + "' has no frames");
  if (!std::isfinite(tr) || tr < 0)
    return MakeError(ErrorCode::kInvalidArgument,
                     "stitch: expected a finite transition duration >= 0 s, got " + std::to_string(tr));
  if (!s) return MakeError(ErrorCode::kInvalidArgument, "stitch: no transition function given");
  if (out->num_joints() == 0 || out->num_frames() == 0) {
    *out = m2;
    return Status::Ok();
  }
  if (!SameLayout(out->skeleton(), m2.skeleton()))
    return MakeError(ErrorCode::kInvalidArgument, "stitch: clips '" + out->name() + "' and '" + m2.name() +
                                                      "' have different skeleton layouts");
  const double ft = out->frame_time();
  if (std::abs(m2.frame_time() - ft) > 1e-4 * ft)
    return MakeError(ErrorCode::kInvalidArgument, "stitch: expected equal frame times, got " + std::to_string(ft) +
                                                      " s and " + std::to_string(m2.frame_time()) +
                                                      " s (resample one clip first)");
  PoseDelta d;
  SubtractFrames(*out, out->num_frames() - 1, m2, 0, &d);
  const PoseDeltaLog dlog = LogDelta(d);
  const int nj = m2.num_joints(), ns = m2.num_slots();
  out->Reserve(out->num_frames() + m2.num_frames() - 1);
  Pose p;  // one scratch row for the whole clip
  p.rotations.resize(nj);
  p.translations.resize(ns);
  for (int f = 1; f < m2.num_frames(); ++f) {
    const double t = f * m2.frame_time();
    const double w = t < tr ? s(t / tr) : 0.0;
    std::copy_n(m2.rotations_data() + static_cast<size_t>(f) * nj, nj, p.rotations.begin());
    std::copy_n(m2.translations_data() + static_cast<size_t>(f) * ns, ns, p.translations.begin());
    AddScaled(dlog, w, p.rotations.data(), p.translations.data());
    out->AppendPose(p);
  }
  return Status::Ok();
}

Result<Motion> Stitch(const Motion& m1, const Motion& m2, double tr, const TransitionFunction& s) {
  if (m1.num_joints() == 0 || m1.num_frames() == 0)
    return MakeError(ErrorCode::kInvalidArgument, "stitch: clip '" + m1.name() + "' has no frames");
  Motion out = m1;
  MG_RETURN_IF_ERROR(AppendStitched(&out, m2, tr, s));
  return out;
}

}  // namespace mg::core
