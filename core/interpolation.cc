#include "core/interpolation.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "core/rotation.h"

namespace mg::core {
namespace {

// Source frame pair (f0, f0 + 1 clamped) and fraction for a time in seconds.
void Locate(const Motion& m, double time_s, int* f0, int* f1, double* frac) {
  const int last = m.num_frames() - 1;
  double x = m.frame_time() > 0 ? time_s / m.frame_time() : 0.0;
  if (!(x > 0)) x = 0;  // also catches NaN
  if (x >= last) {
    *f0 = *f1 = last;
    *frac = 0;
    return;
  }
  double fl = std::floor(x);
  double fr = x - fl;
  // Snap times that are a frame up to rounding (e.g. 3 * (1/120) / (1/120)).
  if (fr > 1.0 - 1e-9) {
    fl += 1;
    fr = 0;
  } else if (fr < 1e-9) {
    fr = 0;
  }
  *f0 = std::min(static_cast<int>(fl), last);
  *f1 = std::min(*f0 + 1, last);
  *frac = fr;
}

}  // namespace

void InterpolateRaw(const Eigen::Quaterniond* rot_a, const Eigen::Vector3d* trans_a, const Eigen::Quaterniond* rot_b,
                    const Eigen::Vector3d* trans_b, int num_joints, int num_slots, double t,
                    Eigen::Quaterniond* rot_out, Eigen::Vector3d* trans_out) {
  if (t == 0.0 || t == 1.0) {  // exact copies (sampling at frame times returns the frames bit for bit)
    const Eigen::Quaterniond* r = t == 0.0 ? rot_a : rot_b;
    const Eigen::Vector3d* p = t == 0.0 ? trans_a : trans_b;
    if (r != rot_out) std::copy_n(r, num_joints, rot_out);
    if (p != trans_out) std::copy_n(p, num_slots, trans_out);
    return;
  }
  for (int j = 0; j < num_joints; ++j) rot_out[j] = Slerp(rot_a[j], rot_b[j], t);
  for (int s = 0; s < num_slots; ++s) trans_out[s] = (1.0 - t) * trans_a[s] + t * trans_b[s];
}

void InterpolatePose(const Pose& a, const Pose& b, double t, Pose* out) {
  assert(a.rotations.size() == b.rotations.size() && a.translations.size() == b.translations.size());
  out->rotations.resize(a.rotations.size());
  out->translations.resize(a.translations.size());
  InterpolateRaw(a.rotations.data(), a.translations.data(), b.rotations.data(), b.translations.data(),
                 static_cast<int>(a.rotations.size()), static_cast<int>(a.translations.size()), t,
                 out->rotations.data(), out->translations.data());
}

Pose InterpolatePose(const Pose& a, const Pose& b, double t) {
  Pose out;
  InterpolatePose(a, b, t, &out);
  return out;
}

void InterpolateFrames(const Motion& a, int fa, const Motion& b, int fb, double t, Pose* out) {
  assert(a.num_joints() == b.num_joints() && a.num_slots() == b.num_slots());
  const int nj = a.num_joints(), ns = a.num_slots();
  out->rotations.resize(nj);
  out->translations.resize(ns);
  InterpolateRaw(a.rotations_data() + static_cast<size_t>(fa) * nj, a.translations_data() + static_cast<size_t>(fa) * ns,
                 b.rotations_data() + static_cast<size_t>(fb) * nj, b.translations_data() + static_cast<size_t>(fb) * ns,
                 nj, ns, t, out->rotations.data(), out->translations.data());
}

void SampleMotion(const Motion& m, double time_s, Pose* out) {
  assert(m.num_frames() > 0);
  int f0, f1;
  double frac;
  Locate(m, time_s, &f0, &f1, &frac);
  InterpolateFrames(m, f0, m, f1, frac, out);
}

Pose SampleMotion(const Motion& m, double time_s) {
  Pose out;
  SampleMotion(m, time_s, &out);
  return out;
}

void SampleMotionInto(const Motion& m, double time_s, Motion* out, int f_out) {
  assert(m.num_frames() > 0 && m.num_joints() == out->num_joints() && m.num_slots() == out->num_slots());
  int f0, f1;
  double frac;
  Locate(m, time_s, &f0, &f1, &frac);
  const int nj = m.num_joints(), ns = m.num_slots();
  Eigen::Quaterniond* rot_out = nj > 0 ? &out->rotation(f_out, 0) : nullptr;
  Eigen::Vector3d* trans_out = ns > 0 ? &out->translation(f_out, 0) : nullptr;
  InterpolateRaw(m.rotations_data() + static_cast<size_t>(f0) * nj, m.translations_data() + static_cast<size_t>(f0) * ns,
                 m.rotations_data() + static_cast<size_t>(f1) * nj, m.translations_data() + static_cast<size_t>(f1) * ns,
                 nj, ns, frac, rot_out, trans_out);
}

}  // namespace mg::core
