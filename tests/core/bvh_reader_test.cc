// BVH reader: real clips from the four shared conversions (counts from the data
// README), one test per rejection rule (message names the line and what was
// expected), and accepted oddities on small inline fixtures.
#include "core/bvh_reader.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "core/file_io.h"
#include "core/kinematics.h"
#include "core/rotation.h"
#include "test_data.h"

namespace mg::core {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// Line numbers of kSmall (used by the rejection tests):
//  1 HIERARCHY        6 JOINT Spine     11 {              16 MOTION
//  2 ROOT Hips        7 {               12 OFFSET 0 3 0   17 Frames: 2
//  3 {                8 OFFSET 0 5 0    13 }              18 Frame Time: 0.0083333
//  4 OFFSET 0 0 0     9 CHANNELS 3 ...  14 }              19 row 0
//  5 CHANNELS 6 ...  10 End Site        15 }              20 row 1
const std::vector<std::string> kSmall = {
    "HIERARCHY",
    "ROOT Hips",
    "{",
    "\tOFFSET 0 0 0",
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation",
    "\tJOINT Spine",
    "\t{",
    "\t\tOFFSET 0 5 0",
    "\t\tCHANNELS 3 Zrotation Yrotation Xrotation",
    "\t\tEnd Site",
    "\t\t{",
    "\t\t\tOFFSET 0 3 0",
    "\t\t}",
    "\t}",
    "}",
    "MOTION",
    "Frames: 2",
    "Frame Time: 0.0083333",
    "0.000 10.000 0.000 0.000 0.000 0.000 0.000 0.000 0.000",
    "1.000 10.000 0.000 90.000 0.000 0.000 0.000 0.000 45.000",
};

std::string Join(const std::vector<std::string>& lines, const std::string& eol = "\n") {
  std::string s;
  for (const auto& l : lines) s += l + eol;
  return s;
}

// kSmall with line `line` (1-based) replaced, or removed.
std::string With(int line, const std::string& text) {
  auto lines = kSmall;
  lines[line - 1] = text;
  return Join(lines);
}
std::string Without(int line) {
  auto lines = kSmall;
  lines.erase(lines.begin() + (line - 1));
  return Join(lines);
}

// Expects rejection with "bvh: f: line N: " and every fragment in the message.
void ExpectError(const std::string& text, int line, const std::vector<std::string>& fragments,
                 const BvhReadOptions& options = {}) {
  auto r = ParseBvh(text, "f", options);
  ASSERT_FALSE(r.ok()) << "accepted:\n" << text;
  const std::string& msg = r.error().message;
  const std::string prefix = "bvh: f: line " + std::to_string(line) + ": ";
  EXPECT_EQ(msg.rfind(prefix, 0), 0u) << "message: " << msg << "\nexpected prefix: " << prefix;
  for (const auto& f : fragments) EXPECT_NE(msg.find(f), std::string::npos) << "message: " << msg << "\nmissing: " << f;
}

Motion ParseOk(const std::string& text) {
  auto r = ParseBvh(text, "f");
  EXPECT_TRUE(r.ok()) << r.error().message;
  if (!r.ok()) return Motion();
  return std::move(r).value();
}

double QuatDistance(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) { return AngleBetween(a, b); }

// ---------------------------------------------------------------- basic parse

TEST(BvhReader, ParsesSmallFixture) {
  Motion m = ParseOk(Join(kSmall));
  ASSERT_EQ(m.num_joints(), 2);
  EXPECT_EQ(m.num_frames(), 2);
  EXPECT_DOUBLE_EQ(m.frame_time(), 0.0083333);
  const Skeleton& sk = m.skeleton();
  EXPECT_EQ(sk.joint(0).name, "Hips");
  EXPECT_EQ(sk.joint(1).name, "Spine");
  EXPECT_EQ(sk.parent(1), 0);
  EXPECT_EQ(sk.num_channels(), 9);
  EXPECT_EQ(sk.RotationOrder(0), "ZYX");
  EXPECT_FALSE(sk.joint(0).end_site.has_value());
  ASSERT_TRUE(sk.joint(1).end_site.has_value());
  EXPECT_EQ(*sk.joint(1).end_site, Eigen::Vector3d(0, 3, 0));
  EXPECT_EQ(sk.joint(1).offset, Eigen::Vector3d(0, 5, 0));
  // Frame 1: root at (1, 10, 0), Rz(90); Spine Rx(45).
  EXPECT_EQ(m.translation(1, 0), Eigen::Vector3d(1, 10, 0));
  EXPECT_LT(QuatDistance(m.rotation(1, 0), Eigen::Quaterniond(Eigen::AngleAxisd(90 * kDeg, Eigen::Vector3d::UnitZ()))),
            1e-12);
  EXPECT_LT(QuatDistance(m.rotation(1, 1), Eigen::Quaterniond(Eigen::AngleAxisd(45 * kDeg, Eigen::Vector3d::UnitX()))),
            1e-12);
  // FK: Spine = root + Rz(90) * (0, 5, 0) = (1 - 5, 10, 0).
  GlobalPose g = ForwardKinematics(m, 1);
  EXPECT_LT((g.positions[1] - Eigen::Vector3d(-4, 10, 0)).norm(), 1e-12);
}

TEST(BvhReader, ComposesRotationChannelsIntrinsicallyInListedOrder) {
  auto lines = kSmall;
  lines[8] = "\t\tCHANNELS 3 Zrotation Xrotation Yrotation";
  lines[18] = "0 0 0 0 0 0 30 -50 70";
  lines[19] = "0 0 0 0 0 0 -120 10 200";
  Motion m = ParseOk(Join(lines));
  ASSERT_EQ(m.num_frames(), 2);
  const double v[2][3] = {{30, -50, 70}, {-120, 10, 200}};
  for (int f = 0; f < 2; ++f) {
    const Eigen::Matrix3d R = AxisRotation(2, v[f][0] * kDeg) * AxisRotation(0, v[f][1] * kDeg) *
                              AxisRotation(1, v[f][2] * kDeg);
    EXPECT_LT((m.rotation(f, 1).toRotationMatrix() - R).norm(), 1e-12) << "frame " << f;
  }
}

// ------------------------------------------------------------ rejected input

TEST(BvhReaderReject, BadKeyword) {
  ExpectError(With(8, "\t\tOFSET 0 5 0"), 8,
              {"expected 'OFFSET', 'CHANNELS', 'JOINT', 'End Site' or '}' in joint 'Spine'", "found 'OFSET'"});
  ExpectError(With(1, "HIERARCHIE"), 1, {"expected 'HIERARCHY'", "found 'HIERARCHIE'"});
  ExpectError(With(2, "JOINT Hips"), 2, {"expected 'ROOT'", "found 'JOINT'"});
  ExpectError(With(16, "MOTOIN"), 16, {"expected 'MOTION'", "found 'MOTOIN'"});
  ExpectError(With(17, "Frame: 2"), 17, {"expected 'Frames:'", "found 'Frame:'"});
  ExpectError(With(18, "Frame Tme: 0.0083333"), 18, {"expected 'Frame Time:'", "'Tme:'"});
  ExpectError(With(10, "\t\tEnd Sight"), 10, {"expected 'End Site'", "'Sight'"});
}

TEST(BvhReaderReject, MissingBrace) {
  ExpectError(Without(7), 7, {"expected '{' after JOINT 'Spine'", "found 'OFFSET'"});
  ExpectError(Without(3), 3, {"expected '{' after ROOT 'Hips'", "found 'OFFSET'"});
  ExpectError(Without(11), 11, {"expected '{' after 'End Site'", "found 'OFFSET'"});
  // The root's closing brace is missing: MOTION is found inside the root.
  ExpectError(Without(15), 15, {"expected '}' to close joint 'Hips' (opened on line 2)", "found 'MOTION'"});
  ExpectError(With(13, "\t\t\tOFFSET 1 1 1"), 13,
              {"expected '}' to close the End Site of joint 'Spine' (opened on line 10)", "found 'OFFSET'"});
  // Hierarchy cut short.
  std::vector<std::string> cut(kSmall.begin(), kSmall.begin() + 9);
  ExpectError(Join(cut), 10, {"expected '}' to close joint 'Spine' (opened on line 6)", "found end of file"});
}

TEST(BvhReaderReject, TooFewValuesOnMotionLine) {
  ExpectError(With(20, "1 10 0 90 0 0 0 0"), 20, {"expected 9 values, got 8"});
  ExpectError(With(19, "0 10 0"), 19, {"expected 9 values, got 3"});
}

TEST(BvhReaderReject, TooManyValuesOnMotionLine) {
  ExpectError(With(19, "0 10 0 0 0 0 0 0 0 0"), 19, {"expected 9 values, got 10"});
  ExpectError(With(20, "1 10 0 90 0 0 0 0 45 1 2 3 4 5 6 7"), 20, {"expected 9 values, got 16"});
}

TEST(BvhReaderReject, WrongChannelName) {
  ExpectError(With(9, "\t\tCHANNELS 3 Zrotation Yrotation Xrotaton"), 9,
              {"expected a channel name (Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation)",
               "found 'Xrotaton'"});
  ExpectError(With(9, "\t\tCHANNELS 3 Zrotation Yrotation Yrotation"), 9, {"channel Yrotation listed twice"});
  ExpectError(With(9, "\t\tCHANNELS 7 Zrotation Yrotation Xrotation"), 9,
              {"expected a channel count 0..6", "found '7'"});
  ExpectError(With(9, "\t\tCHANNELS three Zrotation Yrotation Xrotation"), 9,
              {"expected a channel count 0..6", "found 'three'"});
}

TEST(BvhReaderReject, ChannelsCountMismatch) {
  ExpectError(With(5, "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation"), 5,
              {"CHANNELS: expected 6 channel names (as the count says), got 5"});
  ExpectError(With(9, "\t\tCHANNELS 2 Zrotation Yrotation Xrotation"), 9, {"expected 2 channel names", "got 3"});
}

TEST(BvhReaderReject, NegativeFrameCount) {
  ExpectError(With(17, "Frames: -2"), 17, {"Frames: expected a non-negative integer, got '-2'"});
}

TEST(BvhReaderReject, NonIntegerFrameCount) {
  ExpectError(With(17, "Frames: 2.5"), 17, {"Frames: expected a non-negative integer, got '2.5'"});
  ExpectError(With(17, "Frames: two"), 17, {"expected a non-negative integer, got 'two'"});
  ExpectError(With(17, "Frames:"), 17, {"expected the number of frames, found end of line"});
  ExpectError(With(17, "Frames: 2 3"), 17, {"expected one number", "'3'"});
}

TEST(BvhReaderReject, AbsurdFrameCount) {
  // More rows than the remaining ~100 bytes could hold: rejected before any allocation.
  ExpectError(With(17, "Frames: 1000000"), 17, {"Frames: 1000000 rows of 9 values cannot fit in the remaining"});
  ExpectError(With(17, "Frames: 99999999999999999999999999"), 17, {"more than the limit of 10000000"});
  BvhReadOptions small;
  small.max_frames = 1;
  ExpectError(Join(kSmall), 17, {"Frames: 2 is more than the limit of 1 (BvhReadOptions::max_frames)"}, small);
  // No channels at all: the joint-frame budget still bounds memory.
  const std::string no_channels =
      "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 9000000\nFrame Time: 0.1\n";
  ExpectError(no_channels, 8, {"Frames: 9000000 frames x 1 joints without channels is more than the limit"});
  // One channel, ten channel-less joints: the rows fit in the text, but the unbacked
  // joint-frames are capped (and a smaller clip of the same skeleton is fine).
  std::string sparse = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 1 Yrotation\n";
  for (int i = 0; i < 10; ++i) sparse += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n}\n";
  sparse += "}\nMOTION\n";  // MOTION is line 47
  auto rows = [](int n) {
    std::string r;
    for (int i = 0; i < n; ++i) r += "0\n";
    return r;
  };
  ExpectError(sparse + "Frames: 200000\nFrame Time: 0.1\n" + rows(200000), 48,
              {"Frames: 200000 frames x 10 joints without channels is more than the limit of 2^20"});
  EXPECT_TRUE(ParseBvh(sparse + "Frames: 1000\nFrame Time: 0.1\n" + rows(1000)).ok());
}

// Issue 12: a 6 MB upload declaring Frames: 1000000 grew the process to 428 MB
// (~70x) before failing: the frame array was allocated from the declared count.
// Now it grows as rows arrive, and frame data beyond max(4 x the input,
// memory_floor_bytes) is refused at the row that would pass it.
TEST(BvhReaderReject, FrameMemoryIsBoundedByTheInput) {
  // 3 channels and 12 channel-less joints: 416 bytes of frame data per 6-byte row.
  std::string sk = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
  for (int i = 0; i < 12; ++i) sk += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n}\n";
  sk += "}\nMOTION\n";
  const int motion_line = 1 + static_cast<int>(std::count(sk.begin(), sk.end(), '\n'));
  auto rows = [](int n) {
    std::string r;
    r.reserve(static_cast<size_t>(n) * 6);
    for (int i = 0; i < n; ++i) r += "0 0 0\n";
    return r;
  };
  BvhReadOptions small;
  small.memory_floor_bytes = size_t{1} << 20;  // 1 MiB, so that the 4x rule decides here
  // 20,000 rows = 120 kB of text would take 8.3 MB: refused once past 4 x 120 kB... or the floor.
  const std::string text = sk + "Frames: 20000\nFrame Time: 0.1\n" + rows(20000);
  auto r = ParseBvh(text, "sparse", small);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("BvhReadOptions::max_memory_ratio"), std::string::npos) << r.error().message;
  // The row where it stops: the budget (1 MiB) / 416 bytes per frame = 2520 frames.
  const int budget_rows = static_cast<int>((size_t{1} << 20) / (13 * sizeof(Eigen::Quaterniond)));
  EXPECT_NE(r.error().message.find("line " + std::to_string(motion_line + 2 + budget_rows) + ":"), std::string::npos)
      << r.error().message;
  // A clip of the same skeleton within the budget reads.
  auto ok = ParseBvh(sk + "Frames: 2000\nFrame Time: 0.1\n" + rows(2000), "sparse", small);
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_EQ(ok->num_frames(), 2000);
  // A declared count far above the rows present (truncated) costs only the rows read.
  auto cut = ParseBvh(sk + "Frames: 1000000\nFrame Time: 0.1\n" + rows(1000) + std::string(7'000'000, ' '), "cut", small);
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.error().message.find("truncated motion: expected 1000000 rows"), std::string::npos)
      << cut.error().message;
}

// The frame array grown row by row holds the same values as the rows say.
TEST(BvhReader, GrownFrameArrayMatchesTheRows) {
  std::string t = "HIERARCHY\nROOT r\n{\nOFFSET 1 2 3\nCHANNELS 4 Yposition Zrotation Xrotation Yrotation\n"
                  "JOINT a\n{\nOFFSET 0 1 0\nCHANNELS 1 Xrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n}\n"
                  "MOTION\nFrames: 300\nFrame Time: 0.01\n";
  for (int f = 0; f < 300; ++f)
    t += std::to_string(f) + (f % 7 ? " 0 0 0 " : " 10.5 -20.25 30.125 ") + std::to_string(f % 90) + "\n";
  auto m = ParseBvh(t);
  ASSERT_TRUE(m.ok()) << m.error().message;
  ASSERT_EQ(m->num_frames(), 300);
  for (int f = 0; f < 300; ++f) {
    EXPECT_EQ(m->translation(f, 0), Eigen::Vector3d(1, f, 3)) << f;  // X and Z keep OFFSET
    const double ax = (f % 90) * 3.14159265358979323846 / 180;
    EXPECT_NEAR(m->rotation(f, 1).angularDistance(Eigen::Quaterniond(Eigen::AngleAxisd(ax, Eigen::Vector3d::UnitX()))),
                0, 1e-12)
        << f;
  }
}

TEST(BvhReaderReject, FrameTimeNotPositive) {
  ExpectError(With(18, "Frame Time: 0"), 18, {"Frame Time: expected a positive finite number of seconds, got '0'"});
  ExpectError(With(18, "Frame Time: -0.01"), 18, {"expected a positive finite number of seconds, got '-0.01'"});
  ExpectError(With(18, "Frame Time: nan"), 18, {"expected a positive finite number of seconds, got 'nan'"});
  ExpectError(With(18, "Frame Time: inf"), 18, {"expected a positive finite number of seconds, got 'inf'"});
  ExpectError(With(18, "Frame Time: 1e999"), 18, {"expected a positive finite number of seconds"});
  ExpectError(With(18, "Frame Time:"), 18, {"expected seconds per frame, found end of line"});
}

TEST(BvhReaderReject, NanOrInfValue) {
  ExpectError(With(19, "0 10 nan 0 0 0 0 0 0"), 19, {"value 3: expected a finite number, found 'nan'"});
  ExpectError(With(20, "1 10 0 90 0 0 0 0 -inf"), 20, {"value 9: expected a finite number, found '-inf'"});
  ExpectError(With(20, "1 10 0 90 0 0 0 1e400 45"), 20, {"value 8: expected a finite number, found '1e400'"});
  ExpectError(With(20, "1 10 0 90 0 0 0 0 4x5"), 20, {"value 9: expected a number, found '4x5'"});
  ExpectError(With(12, "\t\t\tOFFSET 0 nan 0"), 12, {"End Site OFFSET: expected a finite number, found 'nan'"});
  ExpectError(With(8, "\t\tOFFSET 0 five 0"), 8, {"OFFSET: expected a number, found 'five'"});
  ExpectError(With(8, "\t\tOFFSET 0 5"), 8, {"OFFSET: expected 3 numbers, got 2"});
  ExpectError(With(8, "\t\tOFFSET 0 5 0 1"), 8, {"OFFSET: expected 3 numbers, got 4"});
}

TEST(BvhReaderReject, EmptyFile) {
  ExpectError("", 1, {"expected 'HIERARCHY', found end of file (the input is empty)"});
  ExpectError("\n\r\n  \t\n", 4, {"expected 'HIERARCHY', found end of file"});
}

TEST(BvhReaderReject, BinaryGarbage) {
  const std::string png("\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\x01\0", 20);
  ExpectError(png, 1, {"expected 'HIERARCHY', found '\\x89PNG'"});
  const std::string nul("\0\0\0\0HIERARCHY", 13);
  ExpectError(nul, 1, {"expected 'HIERARCHY', found '\\x00\\x00\\x00\\x00HIERARCHY'"});
  ExpectError(With(6, std::string("\tJOINT Sp\0ine", 13)), 6, {"contains a control character"});
  ExpectError(With(6, "\tJOINT Sp\xff\xfeine"), 6, {"is not valid UTF-8"});
  ExpectError(With(6, "\tJOINT \xc0\xaf"), 6, {"is not valid UTF-8"});  // overlong '/'
  ExpectError(With(19, std::string("0 10 0 0 0\0 0 0 0 0", 19)), 19, {"value 5: expected a number"});
  // Every byte value once, many times over: must fail cleanly, not crash.
  std::string all;
  for (int rep = 0; rep < 8; ++rep)
    for (int c = 0; c < 256; ++c) all.push_back(static_cast<char>((c * 37 + rep) & 0xff));
  EXPECT_FALSE(ParseBvh(all, "f").ok());
  // Garbage after a valid hierarchy.
  ExpectError(Join(kSmall) + "\x01\x02\x03\n", 21, {"expected end of file after the 2 rows"});
}

TEST(BvhReaderReject, TruncatedMotion) {
  auto lines = kSmall;
  lines[16] = "Frames: 3";
  ExpectError(Join(lines), 21, {"truncated motion: expected 3 rows (Frames: on line 17), got 2"});
  lines.pop_back();
  lines[16] = "Frames: 2";
  ExpectError(Join(lines), 20, {"truncated motion: expected 2 rows (Frames: on line 17), got 1"});
  // Cut in the middle of the last row (no line end): wrong value count for that row.
  std::string cut = Join(kSmall);
  cut.resize(cut.size() - 10);
  ExpectError(cut, 20, {"expected 9 values, got 8"});
}

TEST(BvhReaderReject, ExtraMotionRows) {
  auto lines = kSmall;
  lines.push_back("2 10 0 0 0 0 0 0 0");
  ExpectError(Join(lines), 21, {"expected end of file after the 2 rows declared by Frames: (line 17)",
                                "found another row starting '2'"});
}

TEST(BvhReaderReject, SecondRoot) {
  auto lines = kSmall;
  lines.insert(lines.begin() + 15, {"ROOT Prop", "{", "\tOFFSET 0 0 0", "\tCHANNELS 0", "}"});
  ExpectError(Join(lines), 16, {"second ROOT 'Prop': only one skeleton per file is supported"});
}

TEST(BvhReaderReject, DuplicateJointName) {
  ExpectError(With(6, "\tJOINT Hips"), 6, {"duplicate joint name 'Hips' (first defined on line 2)"});
}

TEST(BvhReaderReject, EmptyJointName) {
  ExpectError(With(6, "\tJOINT   "), 6, {"expected a joint name after 'JOINT', found end of line"});
  ExpectError(With(6, "\tJOINT {"), 6, {"expected a joint name after 'JOINT', found '{'"});
  ExpectError(With(6, "\tJOINT Spine{{"), 6, {"joint name 'Spine{' ends in '{'"});  // found by the fuzzer
}

TEST(BvhReaderReject, MissingOffsetOrMotion) {
  ExpectError(Without(8), 9, {"expected 'OFFSET' in joint 'Spine' before its children, found 'End'"});
  ExpectError(With(12, "\t\t\tCHANNELS 0"), 12, {"expected 'OFFSET' in the End Site of joint 'Spine'", "'CHANNELS'"});
  std::vector<std::string> hierarchy_only(kSmall.begin(), kSmall.begin() + 15);
  ExpectError(Join(hierarchy_only), 16, {"expected 'MOTION' after the hierarchy, found end of file"});
  auto lines = kSmall;
  lines.insert(lines.begin() + 8, "\t\tOFFSET 0 5 0");
  ExpectError(Join(lines), 9, {"second OFFSET in joint 'Spine'"});
  lines = kSmall;
  lines.insert(lines.begin() + 12, {"\t\t}", "\t\tEnd Site", "\t\t{", "\t\t\tOFFSET 0 1 0"});
  ExpectError(Join(lines), 14, {"joint 'Spine' has a second End Site"});
}

TEST(BvhReaderReject, Limits) {
  BvhReadOptions tiny;
  tiny.max_joints = 1;
  ExpectError(Join(kSmall), 6, {"more joints than the limit of 1 (BvhReadOptions::max_joints)"}, tiny);
  tiny = {};
  tiny.max_bytes = 10;
  auto r = ParseBvh(Join(kSmall), "f", tiny);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("bvh: f: input too large: expected at most 10 bytes, got"), std::string::npos);
}

TEST(BvhReaderReject, DeepNestingDoesNotOverflowTheStack) {
  // 100,000 nested joints, never closed: the limit trips, no recursion.
  std::string s = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\n";
  for (int i = 1; i < 100000; ++i) s += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n";
  BvhReadOptions opt;
  opt.max_joints = 1'000'000;
  auto r = ParseBvh(s, "f", opt);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("expected '}' to close joint 'j99999'"), std::string::npos) << r.error().message;
  EXPECT_FALSE(ParseBvh(s, "f").ok());  // default limit: 4096 joints
}

TEST(BvhReaderReject, LineNumbersCountEveryLineEndingStyle) {
  auto lines = kSmall;
  lines[7] = "\t\tOFSET 0 5 0";  // line 8
  for (const std::string eol : {"\n", "\r\n", "\r"}) ExpectError(Join(lines, eol), 8, {"found 'OFSET'"});
  std::string mixed;
  const char* eols[] = {"\r\n", "\n", "\r"};
  for (size_t i = 0; i < lines.size(); ++i) mixed += lines[i] + eols[i % 3];
  ExpectError(mixed, 8, {"found 'OFSET'"});
}

// ------------------------------------------------------------ accepted oddities

void ExpectSameMotion(const Motion& a, const Motion& b) {
  ASSERT_EQ(a.num_frames(), b.num_frames());
  ASSERT_EQ(a.num_joints(), b.num_joints());
  EXPECT_EQ(a.frame_time(), b.frame_time());
  for (int f = 0; f < a.num_frames(); ++f) {
    for (int j = 0; j < a.num_joints(); ++j) EXPECT_EQ(a.rotation(f, j).coeffs(), b.rotation(f, j).coeffs());
    for (int s = 0; s < a.num_slots(); ++s) EXPECT_EQ(a.translation(f, s), b.translation(f, s));
  }
}

TEST(BvhReaderAccept, LineEndings) {
  const Motion lf = ParseOk(Join(kSmall));
  ExpectSameMotion(lf, ParseOk(Join(kSmall, "\r\n")));
  ExpectSameMotion(lf, ParseOk(Join(kSmall, "\r")));
  std::string mixed;
  for (size_t i = 0; i < kSmall.size(); ++i) mixed += kSmall[i] + (i % 2 ? "\r\n" : (i % 3 ? "\r" : "\n"));
  ExpectSameMotion(lf, ParseOk(mixed));
  std::string no_final_eol = Join(kSmall);
  no_final_eol.pop_back();
  ExpectSameMotion(lf, ParseOk(no_final_eol));
  ExpectSameMotion(lf, ParseOk("\xEF\xBB\xBF" + Join(kSmall)));  // UTF-8 BOM
}

TEST(BvhReaderAccept, TabsSpacesAndBlankLines) {
  auto lines = kSmall;
  lines[3] = " \t OFFSET\t0\t 0  0 \t";
  lines[4] = "\t\tCHANNELS\t6 Xposition  Yposition\tZposition Zrotation Yrotation Xrotation \t";
  lines[16] = "Frames:\t2";
  lines[17] = "Frame Time:\t0.0083333";
  lines[18] = "\t0.000 10.000 0.000\t0.000 0.000 0.000 0.000 0.000 0.000   ";
  lines.insert(lines.begin() + 19, "   \t");  // a blank line between rows
  lines.insert(lines.begin() + 5, "");
  lines.push_back("");
  lines.push_back("\t ");
  ExpectSameMotion(ParseOk(Join(kSmall)), ParseOk(Join(lines)));
  auto compact = kSmall;
  compact[16] = "Frames:2";
  compact[17] = "Frame Time:0.0083333";
  ExpectSameMotion(ParseOk(Join(kSmall)), ParseOk(Join(compact)));
}

TEST(BvhReaderAccept, NumberFormats) {
  auto lines = kSmall;
  lines[17] = "Frame Time: .0083333";
  lines[18] = "-0 1e1 -0.0000 +0 .0 0. 2.91706e-15 -1E-300 0";
  lines[19] = "1.0E+0 1000e-2 0 9e1 -0 0 0 0 4.5e+01";
  lines[11] = "\t\t\tOFFSET -0.0000 3e0 1e-320";  // subnormal: accepted
  Motion m = ParseOk(Join(lines));
  ASSERT_EQ(m.num_frames(), 2);
  EXPECT_DOUBLE_EQ(m.frame_time(), 0.0083333);
  EXPECT_EQ(m.translation(0, 0), Eigen::Vector3d(0, 10, 0));
  EXPECT_EQ(m.translation(1, 0), Eigen::Vector3d(1, 10, 0));
  EXPECT_LT(QuatDistance(m.rotation(1, 0), ParseOk(Join(kSmall)).rotation(1, 0)), 1e-15);
  EXPECT_LT(QuatDistance(m.rotation(1, 1), ParseOk(Join(kSmall)).rotation(1, 1)), 1e-15);
  EXPECT_EQ(m.skeleton().joint(1).end_site->y(), 3.0);
}

// Motion values take a short path for plain decimals (bvh_reader.cc ParsePlainDecimal:
// one correctly rounded operation) and from_chars for the rest: either way the value
// is from_chars's, bit for bit. Random values in the formats exporters write, plus the
// edges of the short path (19 / 20 digits, 2^53 +- 1, powers of ten 22 / 23, '+',
// ".5", "5.", exponents), as root positions.
TEST(BvhReaderAccept, MotionValuesAreFromCharsBitForBit) {
  std::vector<std::string> tokens = {"-0", "0.", ".5", "5.", "-.5e+3", "1e5", "1E-05", "+2.5", "1e22", "1e23",
                                     "1e-22", "1e-23", "123e-25", "4.5e+01", "0.000000", "-0.000000",
                                     "1234567890123456789", "12345678901234567890", "9007199254740992",
                                     "9007199254740993", "9007199254740991", "0.9007199254740993", "1.7976931348623157e308",
                                     "2.2250738585072014e-308", "4.9e-324", "000000000000000000001.5", "7e0", "7e-0"};
  std::mt19937_64 rng(20261218);
  std::uniform_real_distribution<double> unit(-1, 1);
  std::uniform_int_distribution<int> pick(0, 5), digits(0, 20), scale(-9, 7);
  char buf[64];
  while (tokens.size() < 6000) {
    const double v = unit(rng) * std::pow(10.0, scale(rng));
    const int d = digits(rng);
    switch (pick(rng)) {
      case 0: std::snprintf(buf, sizeof buf, "%.*f", std::min(d, 9), v); break;
      case 1: std::snprintf(buf, sizeof buf, "%.*e", d, v); break;
      case 2: std::snprintf(buf, sizeof buf, "%.17g", v); break;
      case 3: std::snprintf(buf, sizeof buf, "%.*g", std::max(d, 1), v); break;
      case 4: std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(v * 1e6)); break;
      default: std::snprintf(buf, sizeof buf, "%.6f", v * 100); break;
    }
    tokens.push_back(buf);
  }
  while (tokens.size() % 3) tokens.push_back("0");
  std::string text = Join(std::vector<std::string>(kSmall.begin(), kSmall.begin() + 16));
  text += "Frames: " + std::to_string(tokens.size() / 3) + "\nFrame Time: 0.01\n";
  for (size_t i = 0; i < tokens.size(); i += 3)
    text += tokens[i] + " " + tokens[i + 1] + " " + tokens[i + 2] + " 0 0 0 0 0 0\n";
  Motion m = ParseOk(text);
  ASSERT_EQ(m.num_frames(), static_cast<int>(tokens.size() / 3));
  for (size_t i = 0; i < tokens.size(); ++i) {
    const std::string& t = tokens[i];
    const char* b = t.data() + (t[0] == '+' ? 1 : 0);
    double expected = 0;
    const auto [ptr, ec] = std::from_chars(b, t.data() + t.size(), expected);
    ASSERT_TRUE(ec == std::errc() && ptr == t.data() + t.size()) << t;
    const double got = m.translation(static_cast<int>(i / 3), 0)[static_cast<int>(i % 3)];
    uint64_t got_bits, expected_bits;
    std::memcpy(&got_bits, &got, 8);
    std::memcpy(&expected_bits, &expected, 8);
    EXPECT_EQ(got_bits, expected_bits) << "token '" << t << "': " << got << " vs " << expected;
  }
}

TEST(BvhReaderAccept, JointNamesWithPunctuationAndSpaces) {
  auto lines = kSmall;
  lines[1] = "ROOT mixamorig:Hips";
  lines[5] = "\tJOINT   Left-Arm.001 (copy) \t";
  Motion m = ParseOk(Join(lines));
  EXPECT_EQ(m.skeleton().joint(0).name, "mixamorig:Hips");
  EXPECT_EQ(m.skeleton().joint(1).name, "Left-Arm.001 (copy)");
  lines[5] = "\tJOINT Bras_gauche_\xc3\xa9paule";  // UTF-8
  EXPECT_EQ(ParseOk(Join(lines)).skeleton().joint(1).name, "Bras_gauche_\xc3\xa9paule");
}

TEST(BvhReaderAccept, KeywordsCaseInsensitiveAndBraceOnNameLine) {
  auto lines = kSmall;
  lines[0] = "hierarchy";
  lines[5] = "\tJOINT Spine {";
  lines.erase(lines.begin() + 6);
  lines[8] = "\t\tend site";  // was line 10
  Motion m = ParseOk(Join(lines));
  EXPECT_EQ(m.skeleton().joint(1).name, "Spine");
  EXPECT_TRUE(m.skeleton().joint(1).end_site.has_value());
}

TEST(BvhReaderAccept, JointWithZeroChannels) {
  const std::string text =
      "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"
      " JOINT Fixed\n {\n  OFFSET 1 0 0\n  CHANNELS 0\n"
      "  JOINT NoChannelsLine\n  {\n   OFFSET 0 2 0\n   JOINT Tip\n   {\n    OFFSET 0 0 3\n    CHANNELS 1 Yrotation\n"
      "    End Site\n    {\n     OFFSET 0 0 1\n    }\n   }\n  }\n }\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.5\n5 6 7 90\n";
  Motion m = ParseOk(text);
  ASSERT_EQ(m.num_joints(), 4);
  EXPECT_EQ(m.skeleton().num_channels(), 4);
  EXPECT_TRUE(m.skeleton().joint(1).channels.empty());
  EXPECT_TRUE(m.skeleton().joint(2).channels.empty());
  GlobalPose g = ForwardKinematics(m, 0);
  EXPECT_LT((g.positions[3] - Eigen::Vector3d(6, 8, 10)).norm(), 1e-12);
  // Tip is rotated 90 degrees about Y: its End Site (0, 0, 1) points along +X.
  EXPECT_LT((EndSitePosition(m.skeleton(), 3, g) - Eigen::Vector3d(7, 8, 10)).norm(), 1e-12);
  // A skeleton with no channels at all: rows are empty.
  Motion still = ParseOk("HIERARCHY\nROOT a\n{\nOFFSET 1 2 3\nCHANNELS 0\n}\nMOTION\nFrames: 3\nFrame Time: 0.1\n\n\n\n");
  EXPECT_EQ(still.num_frames(), 3);
  EXPECT_EQ(ForwardKinematics(still, 2).positions[0], Eigen::Vector3d(1, 2, 3));
}

TEST(BvhReaderAccept, PositionChannelsOnEveryJointGiveTheTranslation) {
  const std::string six = "CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation";
  const std::string text = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\n" + six +
                           "\nJOINT Spine\n{\nOFFSET 0 5 0\n" + six +
                           "\nJOINT Head\n{\nOFFSET 0 3 0\n" + six +
                           "\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n}\n}\n"
                           "MOTION\nFrames: 1\nFrame Time: 0.1\n"
                           "10 0 0 0 0 0   1 2 3 90 0 0   0 0 7 0 0 0\n";
  Motion m = ParseOk(text);
  ASSERT_EQ(m.num_slots(), 3);
  EXPECT_EQ(m.LocalTranslation(0, 1), Eigen::Vector3d(1, 2, 3));  // replaces OFFSET (0, 5, 0)
  GlobalPose g = ForwardKinematics(m, 0);
  EXPECT_LT((g.positions[1] - Eigen::Vector3d(11, 2, 3)).norm(), 1e-12);
  // Head: Spine's Rz(90) maps (0, 0, 7) to itself.
  EXPECT_LT((g.positions[2] - Eigen::Vector3d(11, 2, 10)).norm(), 1e-12);
  // End Site (0, 1, 0) under Rz(90) -> (-1, 0, 0).
  EXPECT_LT((EndSitePosition(m.skeleton(), 2, g) - Eigen::Vector3d(10, 2, 10)).norm(), 1e-12);
}

TEST(BvhReaderAccept, MissingPositionAxesKeepTheOffset) {
  const std::string text =
      "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 1 Yposition\nJOINT c\n{\nOFFSET 4 5 6\n"
      "CHANNELS 2 Zposition Xrotation\nEnd Site\n{\nOFFSET 0 0 1\n}\n}\n}\nMOTION\nFrames: 1\nFrame Time: 1\n"
      "2 9 90\n";
  Motion m = ParseOk(text);
  EXPECT_EQ(m.LocalTranslation(0, 0), Eigen::Vector3d(0, 2, 0));
  EXPECT_EQ(m.LocalTranslation(0, 1), Eigen::Vector3d(4, 5, 9));
  GlobalPose g = ForwardKinematics(m, 0);
  EXPECT_LT((EndSitePosition(m.skeleton(), 1, g) - Eigen::Vector3d(4, 6, 9)).norm(), 1e-12);  // Rx(90): z -> -y
}

TEST(BvhReaderAccept, TwoChannelJoint) {
  auto lines = kSmall;
  lines[8] = "\t\tCHANNELS 2 Xrotation Zrotation";
  lines[18] = "0 0 0 0 0 0 30 40";
  lines[19] = "0 0 0 0 0 0 -100 250";
  Motion m = ParseOk(Join(lines));
  EXPECT_EQ(m.skeleton().RotationOrder(1), "XZ");
  const Eigen::Matrix3d R0 = AxisRotation(0, 30 * kDeg) * AxisRotation(2, 40 * kDeg);
  const Eigen::Matrix3d R1 = AxisRotation(0, -100 * kDeg) * AxisRotation(2, 250 * kDeg);
  EXPECT_LT((m.rotation(0, 1).toRotationMatrix() - R0).norm(), 1e-12);
  EXPECT_LT((m.rotation(1, 1).toRotationMatrix() - R1).norm(), 1e-12);
}

TEST(BvhReaderAccept, ZeroFrames) {
  auto lines = kSmall;
  lines[16] = "Frames: 0";
  lines.resize(18);
  Motion m = ParseOk(Join(lines));
  EXPECT_EQ(m.num_frames(), 0);
  EXPECT_EQ(m.num_joints(), 2);
}

TEST(BvhReaderFile, SetsNameToStemAndNamesFileInErrors) {
  const auto dir = test::TempDir();
  ASSERT_TRUE(WriteFileAtomic(dir / "walk_01.bvh", Join(kSmall)).ok());
  auto m = ReadBvhFile(dir / "walk_01.bvh");
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->name(), "walk_01");
  EXPECT_EQ(m->num_frames(), 2);
  ASSERT_TRUE(WriteFileAtomic(dir / "bad.bvh", With(9, "\t\tCHANELS 3 Zrotation Yrotation Xrotation")).ok());
  auto bad = ReadBvhFile(dir / "bad.bvh");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, ErrorCode::kParse);
  EXPECT_EQ(bad.error().message.rfind("bvh: bad.bvh: line 9: ", 0), 0u) << bad.error().message;
  auto missing = ReadBvhFile(dir / "nope.bvh");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  EXPECT_NE(missing.error().message.find("nope.bvh"), std::string::npos);
  BvhReadOptions small;
  small.max_bytes = 16;
  EXPECT_FALSE(ReadBvhFile(dir / "walk_01.bvh", small).ok());
}

// ------------------------------------------------- motion rows in pieces

// Bit-for-bit equality of two parsed motions (memcmp: -0 and 0 differ).
void ExpectSameBits(const Motion& a, const Motion& b) {
  ASSERT_EQ(a.num_frames(), b.num_frames());
  ASSERT_EQ(a.num_joints(), b.num_joints());
  ASSERT_EQ(a.num_slots(), b.num_slots());
  EXPECT_EQ(a.frame_time(), b.frame_time());
  const size_t f = static_cast<size_t>(a.num_frames());
  EXPECT_EQ(std::memcmp(a.rotations_data(), b.rotations_data(), f * a.num_joints() * sizeof(Eigen::Quaterniond)), 0);
  EXPECT_EQ(std::memcmp(a.translations_data(), b.translations_data(), f * a.num_slots() * sizeof(Eigen::Vector3d)), 0);
}

// Parses `text` in pieces of chunk_bytes, the tasks run last to first (or on threads),
// and expects the one-pass result: the same bits, or the same error message.
void ExpectPiecesGiveTheOnePass(const std::string& text, size_t chunk_bytes, bool threads) {
  SCOPED_TRACE("pieces of " + std::to_string(chunk_bytes) + " bytes" + (threads ? ", on threads" : "") + ", text:\n" +
               text.substr(0, 2000));
  BvhReadOptions pieces;
  pieces.motion_chunk_bytes = chunk_bytes;
  size_t calls = 0, largest = 0;
  pieces.run_tasks = [&](size_t n, const std::function<void(size_t)>& task) {
    ++calls;
    largest = std::max(largest, n);
    if (!threads) {
      for (size_t i = n; i-- > 0;) task(i);
      return;
    }
    std::vector<std::thread> pool;
    for (size_t t = 0; t < 3; ++t)
      pool.emplace_back([&, t] {
        for (size_t i = t; i < n; i += 3) task(i);
      });
    for (auto& th : pool) th.join();
  };
  auto one = ParseBvh(text, "f");
  auto many = ParseBvh(text, "f", pieces);
  // The pieces' path ran (the motion text here is always longer than a piece).
  EXPECT_EQ(calls, 2u);
  EXPECT_GT(largest, 1u);
  ASSERT_EQ(one.ok(), many.ok()) << (one.ok() ? many.error().message : one.error().message);
  if (!one.ok()) {
    EXPECT_EQ(one.error().message, many.error().message);
    EXPECT_EQ(one.error().code, many.error().code);
    return;
  }
  ExpectSameBits(*one, *many);
}

// kSmall's hierarchy with `rows` rows of varied numbers, joined by `eols` in turn, with
// blank and blanks-only lines between some rows.
std::vector<std::string> ManyRows(int rows, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> value(-180, 180);
  std::vector<std::string> lines(kSmall.begin(), kSmall.begin() + 16);
  lines.push_back("Frames: " + std::to_string(rows));
  lines.push_back("Frame Time: 0.0083333");
  for (int r = 0; r < rows; ++r) {
    std::string row;
    for (int c = 0; c < 9; ++c) {
      char buf[64];
      const int style = static_cast<int>(rng() % 4);
      const double v = value(rng);
      std::snprintf(buf, sizeof buf, style == 0 ? "%.6f" : style == 1 ? "%.3e" : style == 2 ? "%g" : "%.17g", v);
      row += (c ? (rng() % 5 == 0 ? "\t " : " ") : "") + std::string(buf);
    }
    lines.push_back(row);
    if (rng() % 7 == 0) lines.push_back(rng() % 2 ? "" : " \t ");
  }
  return lines;
}

std::string JoinMixed(const std::vector<std::string>& lines, uint32_t seed, bool final_eol = true) {
  static const char* kEols[] = {"\n", "\r\n", "\r"};
  std::mt19937 rng(seed);
  std::string s;
  for (size_t i = 0; i < lines.size(); ++i) {
    s += lines[i];
    if (i + 1 < lines.size() || final_eol) s += kEols[rng() % 3];
  }
  return s;
}

TEST(BvhReaderPieces, AcceptedTextsGiveTheOnePassBits) {
  const auto lines = ManyRows(60, 1);
  std::vector<std::string> texts = {Join(lines), Join(lines, "\r\n"), Join(lines, "\r"), JoinMixed(lines, 2),
                                    JoinMixed(lines, 3, false), Join(lines) + "\n\n  \t\n"};
  for (const auto& text : texts)
    for (size_t bytes : {1, 2, 3, 7, 64, 100, 999})
      for (bool threads : {false, true}) ExpectPiecesGiveTheOnePass(text, bytes, threads);
}

TEST(BvhReaderPieces, RejectedTextsGiveTheOnePassError) {
  const auto lines = ManyRows(40, 4);
  const int first_row = 18, last_row = static_cast<int>(lines.size()) - 1;  // 0-based
  std::vector<std::vector<std::string>> bad;
  auto with = [&](int at, const std::string& row) {
    auto l = lines;
    l[at] = row;
    bad.push_back(l);
  };
  with(first_row + 5, "1 2 3 4 5 6 7 8 x9");                   // not a number
  with(first_row + 11, "1 2 3 4 5 6 7 8");                     // too few values
  with(last_row - 2, "1 2 3 4 5 6 7 8 9 10");                  // too many
  with(first_row + 20, std::string("1 2 3 4 5 6 7 8 9\x01"));  // a control character
  with(first_row + 3, "1 2 3 nan 5 6 7 8 9");                  // not finite
  auto two = lines;  // two bad rows: the first one is the error
  two[first_row + 9] = "1 2";
  two[first_row + 30] = "1 2 3";
  bad.push_back(two);
  auto extra = lines;  // rows past Frames:, one of them bad too
  extra.push_back("7 7 7 7 7 7 7 7 7");
  extra.push_back("bad");
  bad.push_back(extra);
  auto fewer = lines;  // Frames: fewer than the rows, the row past it bad
  fewer[16] = "Frames: 12";
  fewer[first_row + 14] = "oops";
  bad.push_back(fewer);
  auto zero = lines;
  zero[16] = "Frames: 0";
  bad.push_back(zero);
  auto truncated = lines;  // more declared than there are rows
  truncated[16] = "Frames: 45";
  bad.push_back(truncated);
  truncated[first_row + 35] = "1 2 3 4 5 6 7 8 9 0";  // truncated, but a bad row comes first
  bad.push_back(truncated);
  for (size_t k = 0; k < bad.size(); ++k) {
    SCOPED_TRACE("rejected text " + std::to_string(k));
    for (const auto& text : {Join(bad[k]), Join(bad[k], "\r\n"), JoinMixed(bad[k], 5 + static_cast<uint32_t>(k))}) {
      ASSERT_FALSE(ParseBvh(text, "f").ok());
      for (size_t bytes : {1, 5, 31, 200})
        for (bool threads : {false, true}) ExpectPiecesGiveTheOnePass(text, bytes, threads);
    }
  }
  // The line is the bad row's, counted across pieces (line 28 of the LF text).
  BvhReadOptions pieces;
  pieces.motion_chunk_bytes = 16;
  ExpectError(Join(two), first_row + 10, {"expected 9 values, got 2"}, pieces);
}

TEST(BvhReaderPieces, MemoryBoundStaysTheOnePass) {
  // A skeleton whose frames take far more than their text: the declared frames do not fit
  // the bound, so the one pass reads and refuses at the row it always did.
  std::string s = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n";
  for (int i = 0; i < 4; ++i) s += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n";
  for (int i = 0; i < 4; ++i) s += "}\n";
  s += "}\nMOTION\nFrames: 400\nFrame Time: 0.1\n";
  for (int r = 0; r < 400; ++r) s += "1\n";
  BvhReadOptions tight;
  tight.memory_floor_bytes = 0;
  tight.max_memory_ratio = 0.5;
  auto one = ParseBvh(s, "f", tight);
  ASSERT_FALSE(one.ok());
  tight.motion_chunk_bytes = 64;
  size_t calls = 0;
  tight.run_tasks = [&](size_t n, const std::function<void(size_t)>& task) {
    ++calls;
    for (size_t i = 0; i < n; ++i) task(i);
  };
  auto many = ParseBvh(s, "f", tight);
  ASSERT_FALSE(many.ok());
  EXPECT_EQ(one.error().message, many.error().message);
  EXPECT_EQ(calls, 0u);
}

// --------------------------------------------------------------- real clips

struct Loaded {
  std::filesystem::path path;
  Motion motion;
};

class BvhRealData : public ::testing::Test {
 protected:
  // Parse every file of the four folders once for the whole suite.
  static void SetUpTestSuite() {
    if (loaded_) return;
    loaded_ = new std::map<std::string, std::vector<Loaded>>();
    errors_ = new std::vector<std::string>();
    for (const char* sub : {"cmu", "cmu_daz", "cmu_amc2bvh", "cmu_max"}) {
      const auto start = std::chrono::steady_clock::now();
      for (const auto& p : test::BvhFiles(sub)) {
        auto m = ReadBvhFile(p);
        if (!m.ok()) {
          errors_->push_back(m.error().message);
          continue;
        }
        (*loaded_)[sub].push_back({p, std::move(m).value()});
      }
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::printf("[ bvh      ] %s/: %zu files read + parsed in %.3f s\n", sub, (*loaded_)[sub].size(), s);
    }
  }
  void SetUp() override {
    if (test::BvhFiles("cmu").empty())
      MOGRAPH_DATA_MISSING() << "no BVH data under " << test::DataDir() << " (set MOGRAPH_DATA)";
  }
  static const std::vector<Loaded>& Folder(const std::string& sub) { return (*loaded_)[sub]; }
  static const Motion* Find(const std::string& sub, const std::string& stem) {
    for (const auto& l : Folder(sub))
      if (l.motion.name() == stem) return &l.motion;
    return nullptr;
  }
  static int CountEndSites(const Skeleton& sk) {
    int n = 0;
    for (const auto& j : sk.joints()) n += j.end_site.has_value();
    return n;
  }
  static std::map<std::string, std::vector<Loaded>>* loaded_;
  static std::vector<std::string>* errors_;
};
std::map<std::string, std::vector<Loaded>>* BvhRealData::loaded_ = nullptr;
std::vector<std::string>* BvhRealData::errors_ = nullptr;

TEST_F(BvhRealData, EveryFileParses) {
  for (const auto& e : *errors_) ADD_FAILURE() << e;
  size_t total = 0;
  for (const char* sub : {"cmu", "cmu_daz", "cmu_amc2bvh", "cmu_max"}) {
    EXPECT_EQ(Folder(sub).size(), test::BvhFiles(sub).size()) << sub;
    total += Folder(sub).size();
  }
  EXPECT_EQ(total, 86u + 13u + 2u + 3u);  // data README: 86 + 13 + 2 + 3 files
}

TEST_F(BvhRealData, CmuMatchesReadme) {
  int frames = 0;
  for (const auto& l : Folder("cmu")) {
    const Skeleton& sk = l.motion.skeleton();
    SCOPED_TRACE(l.path.string());
    EXPECT_EQ(sk.num_joints(), 31);
    EXPECT_EQ(sk.num_channels(), 96);
    EXPECT_EQ(CountEndSites(sk), 7);
    EXPECT_EQ(sk.joint(0).name, "Hips");
    ASSERT_EQ(sk.joint(0).channels.size(), 6u);
    EXPECT_EQ(sk.joint(0).channels[0], Channel::kXposition);
    for (int j = 0; j < sk.num_joints(); ++j) EXPECT_EQ(sk.RotationOrder(j), "ZYX");
    EXPECT_DOUBLE_EQ(l.motion.frame_time(), 0.0083333);
    frames += l.motion.num_frames();
  }
  EXPECT_EQ(frames, 74395);
  const Motion* walk = Find("cmu", "07_01");
  ASSERT_NE(walk, nullptr);
  EXPECT_EQ(walk->num_frames(), 317);
  EXPECT_NEAR(walk->fps(), 120.0, 1e-3);
  const Motion* climb = Find("cmu", "01_06");
  ASSERT_NE(climb, nullptr);
  EXPECT_EQ(climb->num_frames(), 5134);
  // Frame 0 is the converter's T-pose: LeftUpLeg Z = -21 degrees, RightUpLeg Z = +21.
  const int left = walk->skeleton().Find("LeftUpLeg"), right = walk->skeleton().Find("RightUpLeg");
  ASSERT_GE(left, 0);
  ASSERT_GE(right, 0);
  EXPECT_LT(AngleBetween(walk->rotation(0, left), Eigen::Quaterniond(Eigen::AngleAxisd(-21 * kDeg, Eigen::Vector3d::UnitZ()))),
            1e-9);
  EXPECT_LT(AngleBetween(walk->rotation(0, right), Eigen::Quaterniond(Eigen::AngleAxisd(21 * kDeg, Eigen::Vector3d::UnitZ()))),
            1e-9);
  // 10 non-root joints with OFFSET 0 0 0.
  int zero = 0;
  for (int j = 1; j < walk->num_joints(); ++j) zero += walk->skeleton().joint(j).offset == Eigen::Vector3d::Zero();
  EXPECT_EQ(zero, 10);
}

TEST_F(BvhRealData, DazMatchesReadme) {
  int frames = 0;
  for (const auto& l : Folder("cmu_daz")) {
    const Skeleton& sk = l.motion.skeleton();
    SCOPED_TRACE(l.path.string());
    EXPECT_EQ(sk.num_joints(), 43);
    EXPECT_EQ(sk.num_channels(), 132);
    EXPECT_EQ(CountEndSites(sk), 14);
    EXPECT_EQ(sk.joint(0).name, "hip");
    EXPECT_EQ(sk.RotationOrder(0), "ZYX");
    for (int j = 1; j < sk.num_joints(); ++j) EXPECT_EQ(sk.RotationOrder(j), "ZXY") << sk.joint(j).name;
    EXPECT_DOUBLE_EQ(l.motion.frame_time(), 0.00833333);
    frames += l.motion.num_frames();
  }
  EXPECT_EQ(frames, 5416);
  ASSERT_NE(Find("cmu_daz", "07_01"), nullptr);
  EXPECT_EQ(Find("cmu_daz", "07_01")->num_frames(), 317);
  EXPECT_GE(Find("cmu_daz", "07_01")->skeleton().Find("leftEye"), 0);
}

TEST_F(BvhRealData, Amc2BvhMatchesReadme) {
  ASSERT_EQ(Folder("cmu_amc2bvh").size(), 2u);
  for (const auto& l : Folder("cmu_amc2bvh")) {
    EXPECT_EQ(l.motion.num_joints(), 31);
    EXPECT_EQ(l.motion.skeleton().num_channels(), 96);
    EXPECT_EQ(CountEndSites(l.motion.skeleton()), 7);
    EXPECT_DOUBLE_EQ(l.motion.frame_time(), 0.033333);  // amc2bvh's default, really 120 fps
    EXPECT_GE(l.motion.skeleton().Find("lfemur"), 0);
  }
  EXPECT_EQ(Find("cmu_amc2bvh", "16_01")->num_frames(), 322);
  EXPECT_EQ(Find("cmu_amc2bvh", "16_02")->num_frames(), 466);
}

TEST_F(BvhRealData, MaxHasMixedOrdersAndLineEndings) {
  ASSERT_EQ(Folder("cmu_max").size(), 3u);
  for (const auto& l : Folder("cmu_max")) {
    const Skeleton& sk = l.motion.skeleton();
    SCOPED_TRACE(l.path.string());
    EXPECT_EQ(sk.num_joints(), 31);
    EXPECT_EQ(sk.num_channels(), 96);
    EXPECT_EQ(CountEndSites(sk), 7);
    int zyx = 0, zxy = 0;
    for (int j = 0; j < sk.num_joints(); ++j) {
      zyx += sk.RotationOrder(j) == "ZYX";
      zxy += sk.RotationOrder(j) == "ZXY";
    }
    EXPECT_EQ(zyx, 19);  // root + 18
    EXPECT_EQ(zxy, 12);
    // The file really mixes CRLF and bare LF (so this exercises mixed endings).
    auto text = ReadFileToString(l.path);
    ASSERT_TRUE(text.ok());
    EXPECT_NE(text->find("\r\n"), std::string::npos);
    EXPECT_NE(text->find("Hips\n"), std::string::npos);
  }
  EXPECT_EQ(Find("cmu_max", "131_01")->num_frames(), 994);
  EXPECT_EQ(Find("cmu_max", "131_02")->num_frames(), 1247);
  EXPECT_EQ(Find("cmu_max", "131_03")->num_frames(), 1102);
}

TEST_F(BvhRealData, CrlfCopyOfARealFileParsesIdentically) {
  const auto files = test::BvhFiles("cmu");
  auto text = ReadFileToString(files.front());
  ASSERT_TRUE(text.ok());
  std::string crlf;
  crlf.reserve(text->size() * 2);
  for (char c : *text) {
    if (c == '\n') crlf += '\r';
    crlf += c;
  }
  auto a = ParseBvh(*text), b = ParseBvh(crlf);
  ASSERT_TRUE(a.ok() && b.ok());
  ExpectSameMotion(*a, *b);
}

TEST_F(BvhRealData, LargestCmuFileInPiecesOnThreadsGivesTheSameBits) {
  const auto files = test::BvhFiles("cmu");
  const auto largest = *std::max_element(files.begin(), files.end(), [](const auto& a, const auto& b) {
    return std::filesystem::file_size(a) < std::filesystem::file_size(b);
  });
  auto text = ReadFileToString(largest);
  ASSERT_TRUE(text.ok());
  for (size_t bytes : {size_t{4096}, size_t{256} << 10}) ExpectPiecesGiveTheOnePass(*text, bytes, true);
}

}  // namespace
}  // namespace mg::core
