// BVH writer: exact text layout, read -> write -> read round trips (every shared
// clip, every rotation order, 1- and 2-channel joints, position channels), curve
// continuity, the 1/2-channel projections against a brute-force search, and
// WriteBvhFile validation.
#include "core/bvh_writer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "core/bvh_reader.h"
#include "core/kinematics.h"
#include "core/rotation.h"
#include "core/test_fixtures.h"
#include "test_data.h"

namespace mg::core {
namespace {

using test::MakeSkeleton;
using test::RandomRotation;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// Round-trip tolerance at the default precision (6 significant digits), relative to
// Skeleton::CharacteristicLength(). Measured max over all 104 shared clips: 1.22e-5
// (angles of a few hundred degrees keep only 3 decimals at %.6g).
constexpr double kRoundTripTolerance6 = 2e-5;

std::vector<Channel> Ch(const std::string& spec) {
  std::vector<Channel> out;
  size_t i = 0;
  while (i < spec.size()) {
    size_t j = spec.find(' ', i);
    if (j == std::string::npos) j = spec.size();
    const std::string name = spec.substr(i, j - i);
    for (Channel c : {Channel::kXposition, Channel::kYposition, Channel::kZposition, Channel::kXrotation,
                      Channel::kYrotation, Channel::kZrotation})
      if (name == ChannelName(c)) out.push_back(c);
    i = j + 1;
  }
  return out;
}

Joint J(const std::string& name, int parent, Eigen::Vector3d offset, const std::string& channels,
        std::optional<Eigen::Vector3d> end_site = std::nullopt) {
  Joint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  j.channels = Ch(channels);
  j.end_site = end_site;
  return j;
}

// Product of axis rotations with random angles in (-180, 180] degrees.
Eigen::Quaterniond RandomAxisProduct(const std::string& axes, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-kPi, kPi);
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (char a : axes) q = q * Eigen::Quaterniond(Eigen::AngleAxisd(u(rng), Eigen::Vector3d::Unit(a - 'X')));
  return q;
}

Motion Reparse(const Motion& m, int precision = 6) {
  BvhWriteOptions o;
  o.precision = precision;
  auto r = ParseBvh(FormatBvh(m, o), "written");
  EXPECT_TRUE(r.ok()) << r.error().message;
  return r.ok() ? std::move(r).value() : Motion();
}

// Max over frames and joints (and End Sites) of |global position a - b|, joints
// matched by name, absolute (file units).
double MaxPositionError(const Motion& a, const Motion& b) {
  if (a.num_frames() != b.num_frames() || a.num_joints() != b.num_joints()) return INFINITY;
  std::vector<Eigen::Quaterniond> oa, ob;
  const auto pa = GlobalPositions(a, &oa), pb = GlobalPositions(b, &ob);
  const int nj = a.num_joints();
  std::vector<int> map(nj);
  for (int j = 0; j < nj; ++j) {
    map[j] = b.skeleton().Find(a.skeleton().joint(j).name);
    if (map[j] < 0) return INFINITY;
  }
  double err = 0;
  for (int f = 0; f < a.num_frames(); ++f)
    for (int j = 0; j < nj; ++j) {
      const size_t ia = static_cast<size_t>(f) * nj + j, ib = static_cast<size_t>(f) * nj + map[j];
      err = std::max(err, (pa[ia] - pb[ib]).norm());
      if (const auto& es = a.skeleton().joint(j).end_site)
        err = std::max(err, ((pa[ia] + oa[ia] * *es) - (pb[ib] + ob[ib] * *b.skeleton().joint(map[j]).end_site)).norm());
    }
  return err;
}

// Numbers of the motion rows of a BVH text (after the "Frame Time:" line).
std::vector<std::vector<double>> MotionRows(const std::string& text) {
  std::vector<std::vector<double>> rows;
  size_t p = text.find("Frame Time:");
  p = text.find('\n', p) + 1;
  while (p < text.size()) {
    const size_t e = text.find('\n', p);
    std::vector<double> row;
    const char* s = text.data() + p;
    const char* end = text.data() + e;
    while (s < end) {
      while (s < end && *s == ' ') ++s;
      if (s == end) break;
      double v;
      auto [ptr, ec] = std::from_chars(s, end, v);
      if (ec != std::errc()) return {};
      row.push_back(v);
      s = ptr;
    }
    rows.push_back(std::move(row));
    p = e + 1;
  }
  return rows;
}

// ------------------------------------------------------------ exact text

TEST(BvhWriter, WritesThePlainDialect) {
  auto sk = MakeSkeleton({
      J("Hips", -1, {0, 0, 0}, "Xposition Yposition Zposition Zrotation Xrotation Yrotation"),
      J("Chest", 0, {0, 5.5, 0}, "Xrotation Yrotation"),
      J("Head", 1, {0, 2, 0}, "", Eigen::Vector3d(0, 1, 0)),
      J("Leg", 0, {1, -2, 1.0 / 3.0}, "Zrotation Yrotation Xrotation", Eigen::Vector3d(0, -3, 0)),
  });
  Motion m(sk, 1.0 / 30.0, 1);
  m.translation(0, 0) = {1, 10.5, -2};
  const std::string expected =
      "HIERARCHY\n"
      "ROOT Hips\n"
      "{\n"
      "\tOFFSET 0 0 0\n"
      "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      "\tJOINT Chest\n"
      "\t{\n"
      "\t\tOFFSET 0 5.5 0\n"
      "\t\tCHANNELS 2 Xrotation Yrotation\n"
      "\t\tJOINT Head\n"
      "\t\t{\n"
      "\t\t\tOFFSET 0 2 0\n"
      "\t\t\tCHANNELS 0\n"
      "\t\t\tEnd Site\n"
      "\t\t\t{\n"
      "\t\t\t\tOFFSET 0 1 0\n"
      "\t\t\t}\n"
      "\t\t}\n"
      "\t}\n"
      "\tJOINT Leg\n"
      "\t{\n"
      "\t\tOFFSET 1 -2 0.333333\n"
      "\t\tCHANNELS 3 Zrotation Yrotation Xrotation\n"
      "\t\tEnd Site\n"
      "\t\t{\n"
      "\t\t\tOFFSET 0 -3 0\n"
      "\t\t}\n"
      "\t}\n"
      "}\n"
      "MOTION\n"
      "Frames: 1\n"
      "Frame Time: 0.0333333333\n"
      "1 10.5 -2 0 0 0 0 0 0 0 0\n";
  EXPECT_EQ(FormatBvh(m), expected);
  BvhWriteOptions p3;
  p3.precision = 3;
  EXPECT_NE(FormatBvh(m, p3).find("\t\tOFFSET 1 -2 0.333\n"), std::string::npos);
  EXPECT_EQ(FormatBvh(Motion()), "");
}

TEST(BvhWriter, PrecisionIsClampedAndAlwaysParses) {
  std::mt19937 rng(7);
  auto sk = MakeSkeleton({J("r", -1, {0, 0, 0}, "Xposition Yposition Zposition Zrotation Yrotation Xrotation"),
                          J("c", 0, {0, 1, 0}, "Zrotation Yrotation Xrotation", Eigen::Vector3d(0, 1, 0))});
  Motion m(sk, 0.01, 20);
  for (int f = 0; f < 20; ++f) {
    m.rotation(f, 0) = RandomRotation(rng);
    m.rotation(f, 1) = RandomRotation(rng);
    m.translation(f, 0) = {f * 1.234567891, 3.14159265, -2.718281828};
  }
  double previous = INFINITY;
  for (int p : {-5, 1, 3, 6, 9, 12, 17, 40}) {
    const double err = MaxPositionError(m, Reparse(m, p)) / sk->CharacteristicLength();
    EXPECT_LE(err, previous * 1.0001 + 1e-15) << "precision " << p;  // more digits, never worse
    previous = err;
  }
  EXPECT_LT(previous, 1e-13);  // 17 digits: exact up to the Euler round trip
}

// The server's deadline covers writing the text: with options.cancel set, FormatBvh
// returns "" (at once when set before; within a frame when set while it writes).
TEST(BvhWriter, CancelFlagStopsTheWriter) {
  std::mt19937 rng(11);
  std::vector<Joint> joints = {J("r", -1, {0, 0, 0}, "Xposition Yposition Zposition Zrotation Yrotation Xrotation")};
  for (int j = 1; j < 30; ++j) {
    std::string name = std::to_string(j);
    name.insert(name.begin(), 'j');  // not "j" + to_string(j): gcc 12's -Wrestrict false positive
    joints.push_back(J(name, j - 1, {0, 1, 0}, "Zrotation Xrotation Yrotation"));
  }
  auto sk = MakeSkeleton(joints);
  const int frames = 20000;  // a 600 s walk at 33 fps: about 26 MB of text at 17 digits
  Motion m(sk, 0.03, frames);
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < 30; ++j) m.rotation(f, j) = RandomRotation(rng);
  BvhWriteOptions o;
  o.precision = 17;
  std::atomic<bool> cancel{false};
  o.cancel = &cancel;
  auto t0 = std::chrono::steady_clock::now();
  const std::string whole = FormatBvh(m, o);  // not set: the whole text, same as without a flag
  const double whole_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  o.cancel = nullptr;
  EXPECT_EQ(whole, FormatBvh(m, o));
  o.cancel = &cancel;
  cancel = true;
  t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(FormatBvh(m, o), "");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), whole_s / 4);
  // Set from another thread while the text is written.
  cancel = false;
  t0 = std::chrono::steady_clock::now();
  std::thread setter([&] {
    std::this_thread::sleep_for(std::chrono::duration<double>(whole_s / 10));
    cancel = true;
  });
  const std::string part = FormatBvh(m, o);
  const double part_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  setter.join();
  EXPECT_EQ(part, "");
  EXPECT_LT(part_s, whole_s * 0.6) << "whole text " << whole_s << " s";
}

// ------------------------------------------------------------ round trips

TEST(BvhWriter, AllRotationOrdersRoundTrip) {
  // BVH lists each channel once, so the 6 Tait-Bryan orders are the 3-axis orders a
  // file can hold (proper orders like XYX would need a channel twice); plus the 6
  // two-axis and 3 one-axis layouts.
  const std::vector<std::string> orders = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "XY", "XZ",
                                           "YX",  "YZ",  "ZX",  "ZY",  "X",   "Y",   "Z"};
  std::mt19937 rng(42);
  for (const auto& order : orders) {
    SCOPED_TRACE(order);
    std::string rot;
    for (char a : order) rot += std::string(rot.empty() ? "" : " ") + a + "rotation";
    auto sk = MakeSkeleton({J("root", -1, {0, 0, 0}, "Xposition Yposition Zposition " + rot),
                            J("mid", 0, {0, 4, 1}, rot),
                            J("tip", 1, {2, 3, 0}, rot, Eigen::Vector3d(0, 0, 1.5))});
    Motion m(sk, 1.0 / 120.0, 40);
    for (int f = 0; f < m.num_frames(); ++f) {
      for (int j = 0; j < 3; ++j)
        m.rotation(f, j) = order.size() == 3 ? RandomRotation(rng) : RandomAxisProduct(order, rng);
      m.translation(f, 0) = {0.5 * f, 9, -0.25 * f};
    }
    const std::string text = FormatBvh(m);
    EXPECT_NE(text.find("CHANNELS " + std::to_string(order.size()) + " " + rot + "\n"), std::string::npos);
    Motion back = Reparse(m, 9);
    ASSERT_EQ(back.num_frames(), m.num_frames());
    for (int j = 0; j < 3; ++j) EXPECT_EQ(back.skeleton().RotationOrder(j), order);
    for (int f = 0; f < m.num_frames(); ++f)
      for (int j = 0; j < 3; ++j) EXPECT_LT(AngleBetween(m.rotation(f, j), back.rotation(f, j)), 1e-7);
    const double L = sk->CharacteristicLength();
    EXPECT_LT(MaxPositionError(m, back) / L, 1e-7);
    // (Precision 6 is checked on smooth curves below and on the real clips: these random
    // frames make the unwrapped 1-2 channel angles random-walk to large magnitudes.)
  }
}

TEST(BvhWriter, PositionChannelsOnNonRootJointsRoundTrip) {
  const std::string six = "Xposition Yposition Zposition Zrotation Yrotation Xrotation";
  auto sk = MakeSkeleton({J("a", -1, {0, 0, 0}, six), J("b", 0, {0, 5, 0}, six),
                          J("c", 1, {0, 3, 0}, "Yposition Xrotation", Eigen::Vector3d(1, 0, 0))});
  std::mt19937 rng(3);
  Motion m(sk, 0.04, 10);
  for (int f = 0; f < 10; ++f) {
    for (int j = 0; j < 3; ++j) m.rotation(f, j) = j == 2 ? RandomAxisProduct("X", rng) : RandomRotation(rng);
    m.translation(f, 0) = {static_cast<double>(f), 1, 2};
    m.translation(f, 1) = {0.5, 4.0 + f, -1};
    m.translation(f, 2) = {0, -7.25, 0};  // x and z equal c's OFFSET (no channels for them)
  }
  Motion back = Reparse(m, 9);
  ASSERT_EQ(back.num_slots(), 3);
  for (int f = 0; f < 10; ++f)
    for (int s = 0; s < 3; ++s) EXPECT_LT((back.translation(f, s) - m.translation(f, s)).norm(), 1e-9);
  EXPECT_LT(MaxPositionError(m, back), 1e-6);
  // An axis without a position channel cannot be stored: it comes back as the OFFSET value.
  m.translation(0, 2).x() = 100;
  EXPECT_EQ(Reparse(m, 9).translation(0, 2), Eigen::Vector3d(0, -7.25, 0));
}

// Channels in any order on any joint: position channels after the rotations, between
// them, in another axis order. Each value must land in its own column (checked on the
// text, not only through our reader, which could share a mistake), and the clip must
// read back exactly.
TEST(BvhWriter, ChannelsInAnyOrderGoToTheirOwnColumns) {
  auto sk = MakeSkeleton({
      J("root", -1, {0, 0, 0}, "Zrotation Yrotation Xrotation Xposition Yposition Zposition"),
      J("mixed", 0, {0, 4, 0}, "Zposition Xrotation Xposition Zrotation Yposition Yrotation"),
      J("after", 1, {1, 2, 0}, "Yrotation Xrotation Zrotation Yposition Zposition Xposition", Eigen::Vector3d(0, 1, 0)),
      J("partial", 0, {2, 0, 3}, "Xrotation Zposition Yrotation", Eigen::Vector3d(1, 0, 0)),
  });
  std::mt19937 rng(11);
  Motion m(sk, 0.05, 12);
  for (int f = 0; f < m.num_frames(); ++f) {
    m.rotation(f, 0) = RandomAxisProduct("ZYX", rng);
    m.rotation(f, 1) = RandomAxisProduct("XZY", rng);
    m.rotation(f, 2) = RandomAxisProduct("YXZ", rng);
    m.rotation(f, 3) = RandomAxisProduct("XY", rng);
    m.translation(f, 0) = {1.0 + f, 2.5, -3.0 * f};
    m.translation(f, 1) = {0.25 * f, 4 + 0.5 * f, -f / 8.0};
    m.translation(f, 2) = {7.0, -0.125 * f, 0.75};
    m.translation(f, 3) = {2, 0, 3 + 0.5 * f};  // only z has a channel; x, y keep the OFFSET
  }
  BvhWriteOptions o;
  o.precision = 17;
  const std::string text = FormatBvh(m, o);
  EXPECT_NE(text.find("CHANNELS 6 Zposition Xrotation Xposition Zrotation Yposition Yrotation\n"), std::string::npos);
  const auto rows = MotionRows(text);
  ASSERT_EQ(rows.size(), 12u);
  for (int f = 0; f < m.num_frames(); ++f) {
    const std::vector<double>& r = rows[f];
    ASSERT_EQ(r.size(), 6u + 6u + 6u + 3u);
    // root: rotations 0-2, positions x y z in 3-5.
    EXPECT_EQ(r[3], m.translation(f, 0).x());
    EXPECT_EQ(r[4], m.translation(f, 0).y());
    EXPECT_EQ(r[5], m.translation(f, 0).z());
    // mixed: Zposition at 6, Xposition at 8, Yposition at 10.
    EXPECT_EQ(r[6], m.translation(f, 1).z());
    EXPECT_EQ(r[8], m.translation(f, 1).x());
    EXPECT_EQ(r[10], m.translation(f, 1).y());
    // after: Y Z X positions at 15, 16, 17.
    EXPECT_EQ(r[15], m.translation(f, 2).y());
    EXPECT_EQ(r[16], m.translation(f, 2).z());
    EXPECT_EQ(r[17], m.translation(f, 2).x());
    // partial: Zposition at 19, between its two rotation channels.
    EXPECT_EQ(r[19], m.translation(f, 3).z());
    // The rotation columns of `mixed` (7, 9, 11) are its X, Z, Y angles, in that order.
    const Eigen::Quaterniond q = EulerToQuaternion(Eigen::Vector3d(r[7], r[9], r[11]) * kDeg, *EulerOrder::Parse("XZY"));
    EXPECT_LT(AngleBetween(q, m.rotation(f, 1)), 1e-12);
  }
  Motion back = Reparse(m, 17);
  for (int j = 0; j < sk->num_joints(); ++j) EXPECT_EQ(back.skeleton().joint(j).channels, sk->joint(j).channels);
  EXPECT_LT(MaxPositionError(m, back), 1e-12);
}

// keep_position_offsets: the OFFSET of an axis with a position channel is written as the
// skeleton has it (default: 0); the motion reads back the same either way.
TEST(BvhWriter, KeepPositionOffsetsWritesTheSkeletonsOffsets) {
  auto sk = MakeSkeleton({J("root", -1, {1, 90, 2}, "Xposition Yposition Zposition Zrotation Yrotation Xrotation"),
                          J("b", 0, {0, 5, 1}, "Yposition Xrotation", Eigen::Vector3d(0, 1, 0))});
  Motion m(sk, 0.1, 2);
  m.translation(1, 0) = {3, 91, 4};
  m.translation(1, 1) = {0, 6, 1};
  BvhWriteOptions keep;
  keep.keep_position_offsets = true;
  const std::string kept = FormatBvh(m, keep), zeroed = FormatBvh(m);
  EXPECT_NE(kept.find("\tOFFSET 1 90 2\n"), std::string::npos);
  EXPECT_NE(kept.find("\t\tOFFSET 0 5 1\n"), std::string::npos);
  EXPECT_NE(zeroed.find("\tOFFSET 0 0 0\n"), std::string::npos);
  EXPECT_NE(zeroed.find("\t\tOFFSET 0 0 1\n"), std::string::npos);
  auto a = ParseBvh(kept), b = ParseBvh(zeroed);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(MaxPositionError(*a, m), 0.0);
  EXPECT_EQ(MaxPositionError(*b, m), 0.0);
}

TEST(BvhWriter, JointsWithoutRotationChannelsAreWrittenAsIdentity) {
  auto sk = MakeSkeleton({J("a", -1, {0, 0, 0}, "Xposition Yposition Zposition"), J("b", 0, {0, 5, 0}, "",
                                                                                     Eigen::Vector3d(0, 1, 0))});
  Motion m(sk, 0.1, 2);
  m.rotation(1, 1) = Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitX()));
  Motion back = Reparse(m);
  EXPECT_EQ(FormatBvh(m).substr(FormatBvh(m).find("Frame Time")), "Frame Time: 0.1\n0 0 0\n0 0 0\n");
  EXPECT_TRUE(back.rotation(1, 1).isApprox(Eigen::Quaterniond::Identity()));
  EXPECT_TRUE(back.rotation(1, 0).isApprox(Eigen::Quaterniond::Identity()));
}

TEST(BvhWriter, SkeletonInAnotherTopologicalOrderIsWrittenDepthFirst) {
  // Breadth-first indices: root, A, B, A1 (child of A). The file lists root, A, A1, B.
  auto sk = MakeSkeleton({J("root", -1, {0, 0, 0}, "Xposition Yposition Zposition Zrotation Yrotation Xrotation"),
                          J("A", 0, {1, 0, 0}, "Zrotation Yrotation Xrotation"),
                          J("B", 0, {-1, 0, 0}, "Xrotation", Eigen::Vector3d(-1, 0, 0)),
                          J("A1", 1, {0, 2, 0}, "Zrotation Xrotation", Eigen::Vector3d(0, 1, 0))});
  std::mt19937 rng(11);
  Motion m(sk, 0.05, 8);
  for (int f = 0; f < 8; ++f) {
    m.rotation(f, 0) = RandomRotation(rng);
    m.rotation(f, 1) = RandomRotation(rng);
    m.rotation(f, 2) = RandomAxisProduct("X", rng);
    m.rotation(f, 3) = RandomAxisProduct("ZX", rng);
    m.translation(f, 0) = {static_cast<double>(f), 0, 0};
  }
  Motion back = Reparse(m, 9);
  ASSERT_EQ(back.num_joints(), 4);
  EXPECT_EQ(back.skeleton().joint(2).name, "A1");
  EXPECT_EQ(back.skeleton().joint(3).name, "B");
  EXPECT_EQ(back.skeleton().parent(2), 1);
  EXPECT_LT(MaxPositionError(m, back), 1e-7);
}

TEST(BvhWriter, ZeroFramesRoundTrip) {
  auto sk = MakeSkeleton({J("r", -1, {0, 0, 0}, "Zrotation Yrotation Xrotation", Eigen::Vector3d(0, 1, 0))});
  Motion m(sk, 0.02, 0);
  Motion back = Reparse(m);
  EXPECT_EQ(back.num_frames(), 0);
  EXPECT_DOUBLE_EQ(back.frame_time(), 0.02);
  EXPECT_EQ(back.num_joints(), 1);
}

// ------------------------------------------------------------ continuity

TEST(BvhWriter, CurvesStayContinuousThroughSeveralTurns) {
  // The root spins three full turns about Y (order YXZ: Y first) with a wobble;
  // the child tumbles about a fixed tilted axis (ZYX: passes near gimbal lock).
  auto sk = MakeSkeleton({J("r", -1, {0, 0, 0}, "Xposition Yposition Zposition Yrotation Xrotation Zrotation"),
                          J("c", 0, {0, 3, 0}, "Zrotation Yrotation Xrotation", Eigen::Vector3d(0, 1, 0))});
  const int n = 360;
  Motion m(sk, 1.0 / 120.0, n);
  const Eigen::Vector3d tumble_axis = Eigen::Vector3d(0.3, 1, 0.2).normalized();
  for (int f = 0; f < n; ++f) {
    const double t = static_cast<double>(f) / n;
    m.rotation(f, 0) = Eigen::AngleAxisd(3 * 2 * kPi * t, Eigen::Vector3d::UnitY()) *
                       Eigen::AngleAxisd(0.2 * std::sin(10 * t), Eigen::Vector3d::UnitX()) *
                       Eigen::AngleAxisd(0.1 * std::cos(7 * t), Eigen::Vector3d::UnitZ());
    m.rotation(f, 1) = Eigen::Quaterniond(Eigen::AngleAxisd(2 * 2 * kPi * t, tumble_axis));
  }
  const std::string text = FormatBvh(m);
  const auto rows = MotionRows(text);
  ASSERT_EQ(static_cast<int>(rows.size()), n);
  double max_step = 0;
  for (int f = 1; f < n; ++f)
    for (int c = 3; c < 9; ++c) max_step = std::max(max_step, std::abs(rows[f][c] - rows[f - 1][c]));
  EXPECT_LT(max_step, 45.0);  // 3 turns / 360 frames = 3 degrees per frame for the yaw
  // The yaw curve winds: about 3 * 360 degrees from first to last frame.
  EXPECT_NEAR(rows[n - 1][3] - rows[0][3], 3 * 360.0 * (n - 1) / n, 1.0);
  EXPECT_LT(MaxPositionError(m, Reparse(m)) / sk->CharacteristicLength(), kRoundTripTolerance6);
}

// ------------------------------------------------------------ projections

// Rotation angle between q and the rotation the writer stores for a joint with the
// given rotation channels.
double WrittenDistance(const Eigen::Quaterniond& q, const std::string& axes) {
  std::string rot;
  for (char a : axes) rot += std::string(rot.empty() ? "" : " ") + a + "rotation";
  auto sk = MakeSkeleton({J("r", -1, {0, 0, 0}, rot, Eigen::Vector3d(0, 1, 0))});
  Motion m(sk, 0.1, 1);
  m.rotation(0, 0) = q;
  Motion back = Reparse(m, 15);
  return AngleBetween(q, back.rotation(0, 0));
}

TEST(BvhWriter, OneAndTwoChannelProjectionsAreTheNearestRotation) {
  std::mt19937 rng(5);
  for (const std::string axes : {"XY", "XZ", "YX", "YZ", "ZX", "ZY"}) {
    for (int trial = 0; trial < 3; ++trial) {
      const Eigen::Quaterniond q = RandomRotation(rng);
      const double written = WrittenDistance(q, axes);
      // Brute force over a 1-degree grid: the optimum can only be better than any grid point.
      double best = INFINITY;
      const Eigen::Vector3d e1 = Eigen::Vector3d::Unit(axes[0] - 'X'), e2 = Eigen::Vector3d::Unit(axes[1] - 'X');
      for (int i = 0; i < 360; ++i) {
        const Eigen::Quaterniond qa(Eigen::AngleAxisd(i * kDeg, e1));
        for (int k = 0; k < 360; ++k)
          best = std::min(best, AngleBetween(q, qa * Eigen::Quaterniond(Eigen::AngleAxisd(k * kDeg, e2))));
      }
      EXPECT_LE(written, best + 1e-9) << axes << " trial " << trial;
      EXPECT_GT(written, best - 2 * kDeg);  // and the grid gets within a couple of degrees of it
    }
  }
  for (const std::string axis : {"X", "Y", "Z"}) {
    for (int trial = 0; trial < 3; ++trial) {
      const Eigen::Quaterniond q = RandomRotation(rng);
      double best = INFINITY;
      for (int i = 0; i < 36000; ++i)
        best = std::min(best, AngleBetween(q, Eigen::Quaterniond(Eigen::AngleAxisd(
                                                  i * 0.01 * kDeg, Eigen::Vector3d::Unit(axis[0] - 'X')))));
      EXPECT_LE(WrittenDistance(q, axis), best + 1e-9) << axis;
    }
  }
}

// ------------------------------------------------------------ files

TEST(BvhWriterFile, WritesAtomicallyAndReadsBack) {
  std::mt19937 rng(9);
  auto sk = MakeSkeleton({J("Hips", -1, {0, 0, 0}, "Xposition Yposition Zposition Zrotation Yrotation Xrotation"),
                          J("mixamorig:Spine-1.001", 0, {0, 5, 0}, "Zrotation Xrotation Yrotation",
                            Eigen::Vector3d(0, 2, 0))});
  Motion m(sk, 1.0 / 120.0, 30);
  for (int f = 0; f < 30; ++f) {
    m.rotation(f, 0) = RandomRotation(rng);
    m.rotation(f, 1) = RandomRotation(rng);
    m.translation(f, 0) = {f * 0.1, 17, 3};
  }
  const auto path = test::TempDir() / "written_clip.bvh";
  ASSERT_TRUE(WriteBvhFile(m, path).ok());
  auto back = ReadBvhFile(path);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->name(), "written_clip");
  EXPECT_EQ(back->skeleton().joint(1).name, "mixamorig:Spine-1.001");
  EXPECT_LT(MaxPositionError(m, *back) / sk->CharacteristicLength(), kRoundTripTolerance6);
  for (const auto& e : std::filesystem::directory_iterator(test::TempDir()))
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << "left behind: " << e.path();
}

TEST(BvhWriterFile, RejectsMotionsThatWouldNotReadBack) {
  auto sk = MakeSkeleton({J("r", -1, {0, 0, 0}, "Xposition Yposition Zposition Zrotation Yrotation Xrotation")});
  const auto dir = test::TempDir();
  auto expect_error = [&](const Motion& m, const std::string& fragment, ErrorCode code = ErrorCode::kInvalidArgument,
                          const std::filesystem::path& path = {}) {
    const auto p = path.empty() ? dir / "rejected.bvh" : path;
    Status s = WriteBvhFile(m, p);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.error().code, code);
    EXPECT_NE(s.error().message.find(fragment), std::string::npos) << s.error().message;
    EXPECT_FALSE(std::filesystem::exists(p));
  };
  expect_error(Motion(), "motion has no skeleton");
  Motion m(sk, 0.01, 3);
  m.rotation(1, 0).coeffs()[2] = NAN;
  expect_error(m, "non-finite rotation at frame 1, joint 'r'");
  Motion t(sk, 0.01, 3);
  t.translation(2, 0).y() = INFINITY;
  expect_error(t, "non-finite translation at frame 2, joint 'r'");
  Motion zero_time(sk, 0.0, 3);
  expect_error(zero_time, "expected a positive finite frame time");
  for (const std::string bad : {"a\nb", " lead", "trail\t", "brace{"}) {
    auto bad_sk = MakeSkeleton({J(bad, -1, {0, 0, 0}, "Zrotation")});
    expect_error(Motion(bad_sk, 0.1, 1), "name");
  }
  expect_error(Motion(sk, 0.1, 1), "", ErrorCode::kIo, dir / "no_such_dir" / "x.bvh");
}

// ------------------------------------------------------------ real clips

TEST(BvhWriterRealData, EveryFileRoundTrips) {
  if (test::BvhFiles("cmu").empty()) MOGRAPH_DATA_MISSING() << "no BVH data under " << test::DataDir() << " (set MOGRAPH_DATA)";
  double worst_rel = 0, worst_abs = 0;
  std::string worst_file;
  int files = 0;
  for (const char* sub : {"cmu", "cmu_daz", "cmu_amc2bvh", "cmu_max"}) {
    for (const auto& path : test::BvhFiles(sub)) {
      SCOPED_TRACE(path.string());
      auto a = ReadBvhFile(path);
      ASSERT_TRUE(a.ok()) << a.error().message;
      const std::string text = FormatBvh(*a);
      auto b = ParseBvh(text, "written");
      ASSERT_TRUE(b.ok()) << b.error().message;
      ++files;
      // Layout: same joints, parents, channels (same order), End Sites, frames.
      const Skeleton& sa = a->skeleton();
      const Skeleton& sb = b->skeleton();
      ASSERT_EQ(sa.num_joints(), sb.num_joints());
      for (int j = 0; j < sa.num_joints(); ++j) {
        EXPECT_EQ(sa.joint(j).name, sb.joint(j).name);
        EXPECT_EQ(sa.parent(j), sb.parent(j));
        EXPECT_EQ(sa.joint(j).channels, sb.joint(j).channels);
        ASSERT_EQ(sa.joint(j).end_site.has_value(), sb.joint(j).end_site.has_value());
        if (sa.joint(j).end_site) {
          EXPECT_LT((*sa.joint(j).end_site - *sb.joint(j).end_site).norm(), 1e-5 * sa.CharacteristicLength());
        }
      }
      EXPECT_TRUE(sa.SameTopology(sb, 1e-5 * sa.CharacteristicLength()));
      ASSERT_EQ(a->num_frames(), b->num_frames());
      EXPECT_NEAR(b->frame_time(), a->frame_time(), 1e-9 * a->frame_time());
      // Text: LF only, one line per frame, no 360-degree jumps in any rotation curve.
      EXPECT_EQ(text.find('\r'), std::string::npos);
      const auto rows = MotionRows(text);
      ASSERT_EQ(static_cast<int>(rows.size()), a->num_frames());
      std::vector<int> rot_cols;
      int col = 0;
      for (const auto& j : sa.joints())
        for (Channel c : j.channels) {
          if (IsRotation(c)) rot_cols.push_back(col);
          ++col;
        }
      double max_step = 0;
      for (size_t f = 1; f < rows.size(); ++f)
        for (int c : rot_cols) max_step = std::max(max_step, std::abs(rows[f][c] - rows[f - 1][c]));
      EXPECT_LE(max_step, 180.001);
      // Global positions of joints and End Sites.
      const double abs_err = MaxPositionError(*a, *b);
      const double rel_err = abs_err / sa.CharacteristicLength();
      EXPECT_LE(rel_err, kRoundTripTolerance6);
      if (rel_err > worst_rel) {
        worst_rel = rel_err;
        worst_file = path.filename().string();
      }
      worst_abs = std::max(worst_abs, abs_err);
    }
  }
  EXPECT_EQ(files, 104);
  std::printf("[ bvh      ] round trip of %d files (precision 6): max error %.3g x CharacteristicLength (%s), "
              "max abs %.3g file units\n",
              files, worst_rel, worst_file.c_str(), worst_abs);
}

}  // namespace
}  // namespace mg::core
