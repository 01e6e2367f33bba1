#include "core/blending.h"

#include <cmath>
#include <string>

#include "core/interpolation.h"
#include "core/posture.h"
#include "core/stitching.h"

namespace mg::core {
namespace {

Status CheckPair(const Motion& m1, const Motion& m2, const char* what) {
  if (m1.num_joints() == 0 || m1.num_frames() == 0 || m2.num_joints() == 0 || m2.num_frames() == 0)
    return MakeError(ErrorCode::kInvalidArgument, std::string(what) + ": a clip has no frames");
  if (!SameLayout(m1.skeleton(), m2.skeleton()))
    return MakeError(ErrorCode::kInvalidArgument, std::string(what) + ": clips '" + m1.name() + "' and '" + m2.name() +
                                                      "' have different skeleton layouts");
  if (m1.num_frames() != m2.num_frames())
    return MakeError(ErrorCode::kInvalidArgument, std::string(what) + ": expected equal frame counts, got " +
                                                      std::to_string(m1.num_frames()) + " and " +
                                                      std::to_string(m2.num_frames()));
  if (std::abs(m1.frame_time() - m2.frame_time()) > 1e-4 * m1.frame_time())
    return MakeError(ErrorCode::kInvalidArgument, std::string(what) + ": expected equal frame times, got " +
                                                      std::to_string(m1.frame_time()) + " s and " +
                                                      std::to_string(m2.frame_time()) + " s (resample first)");
  return Status::Ok();
}

// weight_of_m2(f) for every frame; checks finiteness.
template <class WeightOfM2>
Result<Motion> BlendImpl(const Motion& m1, const Motion& m2, WeightOfM2 weight_of_m2, const char* what) {
  Motion out = m1;
  const int nj = m1.num_joints(), ns = m1.num_slots();
  for (int f = 0; f < m1.num_frames(); ++f) {
    const double w = weight_of_m2(f);
    if (!std::isfinite(w))
      return MakeError(ErrorCode::kInvalidArgument,
                       std::string(what) + ": weight of frame " + std::to_string(f) + " is not finite");
    InterpolateRaw(m1.rotations_data() + static_cast<size_t>(f) * nj, m1.translations_data() + static_cast<size_t>(f) * ns,
                   m2.rotations_data() + static_cast<size_t>(f) * nj, m2.translations_data() + static_cast<size_t>(f) * ns,
                   nj, ns, w, nj > 0 ? &out.rotation(f, 0) : nullptr, ns > 0 ? &out.translation(f, 0) : nullptr);
  }
  return out;
}

}  // namespace

Result<Motion> Blend(const Motion& m1, const Motion& m2, const std::function<double(double)>& s) {
  MG_RETURN_IF_ERROR(CheckPair(m1, m2, "blend"));
  if (!s) return MakeError(ErrorCode::kInvalidArgument, "blend: no weight function given");
  const int n = m1.num_frames();
  return BlendImpl(m1, m2, [&](int f) { return s(n > 1 ? static_cast<double>(f) / (n - 1) : 0.0); }, "blend");
}

Result<Motion> BlendWithWeights(const Motion& m1, const Motion& m2, std::span<const double> weights) {
  MG_RETURN_IF_ERROR(CheckPair(m1, m2, "blend"));
  if (weights.size() != static_cast<size_t>(m1.num_frames()))
    return MakeError(ErrorCode::kInvalidArgument, "blend: expected " + std::to_string(m1.num_frames()) +
                                                      " weights (one per frame), got " + std::to_string(weights.size()));
  return BlendImpl(m1, m2, [&](int f) { return weights[static_cast<size_t>(f)]; }, "blend");
}

std::vector<double> KovarAlphaWeights(int k) {
  std::vector<double> a(k > 0 ? static_cast<size_t>(k) : 0);
  for (int p = 0; p < k; ++p) a[static_cast<size_t>(p)] = KovarAlpha(p, k);
  return a;
}

Result<Motion> BlendTransition(const Motion& m1_tail, const Motion& m2_head, std::span<const double> alpha) {
  MG_RETURN_IF_ERROR(CheckPair(m1_tail, m2_head, "blend transition"));
  if (alpha.size() != static_cast<size_t>(m1_tail.num_frames()))
    return MakeError(ErrorCode::kInvalidArgument, "blend transition: expected " +
                                                      std::to_string(m1_tail.num_frames()) + " weights, got " +
                                                      std::to_string(alpha.size()));
  return BlendImpl(m1_tail, m2_head, [&](int p) { return 1.0 - alpha[static_cast<size_t>(p)]; }, "blend transition");
}

Result<Motion> BlendTransition(const Motion& m1_tail, const Motion& m2_head) {
  const std::vector<double> alpha = KovarAlphaWeights(m1_tail.num_frames());
  return BlendTransition(m1_tail, m2_head, alpha);
}

}  // namespace mg::core
