#include "core/bvh_writer.h"

#include <Eigen/SVD>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <utility>
#include <vector>

#include "core/file_io.h"
#include "core/rotation.h"

namespace mg::core {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

void AppendNumber(std::string& out, double v, int precision) {
  if (v == 0) v = 0.0;  // "-0" (e.g. atan2(-0, 1)) is written as "0"
  char buf[48];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, precision);
  if (ec != std::errc()) return;  // cannot happen with 48 bytes and precision <= 17
  out.append(buf, ptr);
}

// Joints depth-first from the root, children in index order (the file order).
std::vector<int> DepthFirstOrder(const Skeleton& sk) {
  std::vector<int> order;
  order.reserve(sk.num_joints());
  std::vector<int> stack = {0};
  while (!stack.empty()) {
    const int j = stack.back();
    stack.pop_back();
    order.push_back(j);
    const auto& ch = sk.children(j);
    for (auto it = ch.rbegin(); it != ch.rend(); ++it) stack.push_back(*it);
  }
  return order;
}

void Indent(std::string& out, int depth) { out.append(static_cast<size_t>(depth), '\t'); }

void AppendOffset(std::string& out, const Eigen::Vector3d& o, int precision) {
  out += "OFFSET";
  for (int k = 0; k < 3; ++k) {
    out += ' ';
    AppendNumber(out, o[k], precision);
  }
  out += '\n';
}

void AppendHierarchy(std::string& out, const Skeleton& sk, int precision, bool keep_position_offsets) {
  out += "HIERARCHY\n";
  // Explicit stack (joint, next child) so that long chains cannot overflow the C++ stack.
  std::vector<std::pair<int, size_t>> stack;
  auto open = [&](int j) {
    const int depth = static_cast<int>(stack.size());
    const Joint& jt = sk.joint(j);
    Indent(out, depth);
    out += j == 0 ? "ROOT " : "JOINT ";
    out += jt.name;
    out += '\n';
    Indent(out, depth);
    out += "{\n";
    Indent(out, depth + 1);
    // An axis that has a position channel is written with OFFSET 0 there: the
    // channel carries the whole local translation (our reader: channels replace
    // OFFSET; three.js BVHLoader: channel + OFFSET; Blender, any joint: channels
    // replace OFFSET). With 0 all three read the same positions (tests/interop).
    Eigen::Vector3d offset = jt.offset;
    if (!keep_position_offsets)
      for (Channel c : jt.channels)
        if (!IsRotation(c)) offset[ChannelAxis(c)] = 0.0;
    AppendOffset(out, offset, precision);
    Indent(out, depth + 1);
    out += "CHANNELS ";
    out += std::to_string(jt.channels.size());
    for (Channel c : jt.channels) {
      out += ' ';
      out += ChannelName(c);
    }
    out += '\n';
    stack.emplace_back(j, 0);
  };
  open(0);
  while (!stack.empty()) {
    auto& [j, next] = stack.back();
    const auto& ch = sk.children(j);
    if (next < ch.size()) {
      open(ch[next++]);  // invalidates j / next
      continue;
    }
    const int depth = static_cast<int>(stack.size()) - 1;
    const Joint& jt = sk.joint(j);
    if (jt.end_site) {
      Indent(out, depth + 1);
      out += "End Site\n";
      Indent(out, depth + 1);
      out += "{\n";
      Indent(out, depth + 2);
      AppendOffset(out, *jt.end_site, precision);
      Indent(out, depth + 1);
      out += "}\n";
    }
    Indent(out, depth);
    out += "}\n";
    stack.pop_back();
  }
}

// How one joint's rotation becomes its channels' angles (radians, listed order).
struct RotationWriter {
  int num_rot = 0;
  std::array<int, 3> axes{};
  EulerOrder order;
  Eigen::Vector3d previous = Eigen::Vector3d::Zero();
  bool first = true;

  Eigen::Vector3d Angles(const Eigen::Quaterniond& qin) {
    Eigen::Vector3d a = Eigen::Vector3d::Zero();
    const double norm = qin.norm();  // a zero quaternion (uninitialised data) is written as identity
    const Eigen::Quaterniond q =
        norm > 1e-300 ? Eigen::Quaterniond(qin.coeffs() / norm) : Eigen::Quaterniond::Identity();
    if (num_rot == 3) {
      const Eigen::Matrix3d R = q.toRotationMatrix();
      a = first ? MatrixToEuler(R, order) : MatrixToEulerNear(R, order, previous);
    } else if (num_rot == 2) {
      // Quaternion dot with Q(a1, alpha) * Q(a2, beta) = u^T M v, u = (cos, sin)(alpha/2),
      // v = (cos, sin)(beta/2); e_a1 * e_a2 = sigma * e_c for the third axis c.
      const int a1 = axes[0], a2 = axes[1], c = 3 - a1 - a2;
      const double sigma = ((a2 - a1 + 3) % 3) == 1 ? 1.0 : -1.0;
      Eigen::Matrix2d M;
      M << q.w(), q.vec()[a2], q.vec()[a1], sigma * q.vec()[c];
      Eigen::JacobiSVD<Eigen::Matrix2d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
      const Eigen::Vector2d u = svd.matrixU().col(0), v = svd.matrixV().col(0);
      a[0] = 2.0 * std::atan2(u[1], u[0]);
      a[1] = 2.0 * std::atan2(v[1], v[0]);
    } else if (num_rot == 1) {
      a[0] = 2.0 * std::atan2(q.vec()[axes[0]], q.w());
    }
    if (num_rot < 3) {
      for (int k = 0; k < num_rot; ++k) a[k] = first ? WrapAngle(a[k]) : previous[k] + WrapAngle(a[k] - previous[k]);
    }
    previous = a;
    first = false;
    return a;
  }
};

std::string CheckName(const std::string& name) {
  if (name.empty()) return "is empty";
  for (unsigned char c : name)
    if (c < 0x20 || c == 0x7f) return "contains a control character";
  auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f'; };
  if (blank(name.front()) || blank(name.back())) return "has leading or trailing blanks";
  if (name.back() == '{') return "ends in '{'";
  return "";
}

}  // namespace

std::string FormatBvh(const Motion& motion, const BvhWriteOptions& options) {
  if (!motion.skeleton_ptr()) return {};
  const Skeleton& sk = motion.skeleton();
  const int precision = std::clamp(options.precision, 1, 17);
  std::string out;
  out.reserve(static_cast<size_t>(sk.num_joints()) * 64 +
              static_cast<size_t>(motion.num_frames()) * static_cast<size_t>(sk.num_channels()) * (precision + 4));
  AppendHierarchy(out, sk, precision, options.keep_position_offsets);

  out += "MOTION\nFrames: ";
  out += std::to_string(motion.num_frames());
  out += "\nFrame Time: ";
  AppendNumber(out, motion.frame_time(), 9);
  out += '\n';

  const std::vector<int> order = DepthFirstOrder(sk);
  std::vector<RotationWriter> rot(sk.num_joints());
  std::vector<size_t> rot_col(sk.num_joints(), 0);  // first angle column of joint j
  size_t num_rot_cols = 0;
  for (int j : order) {
    for (Channel c : sk.joint(j).channels)
      if (IsRotation(c)) rot[j].axes[rot[j].num_rot++] = ChannelAxis(c);
    if (rot[j].num_rot == 3) rot[j].order.axes = rot[j].axes;
    rot_col[j] = num_rot_cols;
    num_rot_cols += rot[j].num_rot;
  }
  // Pass 1: continuous angle curves (radians), frames x rotation columns.
  const size_t frames = static_cast<size_t>(motion.num_frames());
  const auto cancelled = [&] { return options.cancel && options.cancel->load(std::memory_order_relaxed); };
  std::vector<double> angles(frames * num_rot_cols);
  for (size_t f = 0; f < frames; ++f) {
    if (cancelled()) return {};
    for (int j : order) {
      if (rot[j].num_rot == 0) continue;
      const Eigen::Vector3d a = rot[j].Angles(motion.rotation(static_cast<int>(f), j));
      for (int k = 0; k < rot[j].num_rot; ++k) angles[f * num_rot_cols + rot_col[j] + k] = a[k];
    }
  }
  // Shift each curve by whole turns so that its range is centred on 0: same rotations,
  // same continuity, but fewer digits before the decimal point, hence more after it
  // (unwrapped curves can drift by +-360 degrees; with %.6g that costs precision).
  constexpr double kTwoPi = 2.0 * 3.14159265358979323846;
  for (size_t c = 0; c < num_rot_cols && frames > 0; ++c) {
    double lo = angles[c], hi = angles[c];
    for (size_t f = 1; f < frames; ++f) {
      lo = std::min(lo, angles[f * num_rot_cols + c]);
      hi = std::max(hi, angles[f * num_rot_cols + c]);
    }
    const double turns = std::round(0.5 * (lo + hi) / kTwoPi);
    if (turns != 0)
      for (size_t f = 0; f < frames; ++f) angles[f * num_rot_cols + c] -= turns * kTwoPi;
  }
  // Pass 2: text rows.
  for (size_t f = 0; f < frames; ++f) {
    if (cancelled()) return {};
    bool first_value = true;
    for (int j : order) {
      const Joint& jt = sk.joint(j);
      const int slot = sk.translation_slot(j);
      const double* a = angles.data() + f * num_rot_cols + rot_col[j];
      for (Channel c : jt.channels) {
        if (!first_value) out += ' ';
        first_value = false;
        if (IsRotation(c)) {
          AppendNumber(out, *a++ * kRadToDeg, precision);
        } else {
          AppendNumber(out, motion.translation(static_cast<int>(f), slot)[ChannelAxis(c)], precision);
        }
      }
    }
    out += '\n';
  }
  return out;
}

Status WriteBvhFile(const Motion& motion, const std::filesystem::path& path, const BvhWriteOptions& options) {
  const std::string where = "bvh: write " + path.string() + ": ";
  if (!motion.skeleton_ptr()) return MakeError(ErrorCode::kInvalidArgument, where + "motion has no skeleton");
  if (!std::isfinite(motion.frame_time()) || motion.frame_time() <= 0)
    return MakeError(ErrorCode::kInvalidArgument,
                     where + "expected a positive finite frame time, got " + std::to_string(motion.frame_time()));
  const Skeleton& sk = motion.skeleton();
  for (int j = 0; j < sk.num_joints(); ++j) {
    const std::string problem = CheckName(sk.joint(j).name);
    if (!problem.empty())
      return MakeError(ErrorCode::kInvalidArgument,
                       where + "joint " + std::to_string(j) + " name '" + sk.joint(j).name + "' " + problem);
  }
  const size_t nr = static_cast<size_t>(motion.num_frames()) * motion.num_joints();
  for (size_t i = 0; i < nr; ++i)
    if (!motion.rotations_data()[i].coeffs().allFinite())
      return MakeError(ErrorCode::kInvalidArgument,
                       where + "non-finite rotation at frame " + std::to_string(i / motion.num_joints()) + ", joint '" +
                           sk.joint(static_cast<int>(i % motion.num_joints())).name + "'");
  const size_t nt = static_cast<size_t>(motion.num_frames()) * motion.num_slots();
  for (size_t i = 0; i < nt; ++i)
    if (!motion.translations_data()[i].allFinite())
      return MakeError(ErrorCode::kInvalidArgument,
                       where + "non-finite translation at frame " + std::to_string(i / motion.num_slots()) +
                           ", joint '" + sk.joint(sk.translated_joints()[i % motion.num_slots()]).name + "'");
  return WriteFileAtomic(path, FormatBvh(motion, options));
}

}  // namespace mg::core
