#include "core/bvh_reader.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fmt/format.h>
#include <memory>
#include <optional>
#include <string>
#include <system_error>
#include <unordered_map>
#include <utility>
#include <vector>

#include "core/file_io.h"
#include "core/rotation.h"

namespace mg::core {
namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f'; }
bool IsEol(char c) { return c == '\n' || c == '\r'; }
bool IsSpace(char c) { return IsBlank(c) || IsEol(c); }

char Lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }

// ASCII case-insensitive equality (keywords, channel names).
bool IEq(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (Lower(a[i]) != Lower(b[i])) return false;
  return true;
}

bool IStartsWith(std::string_view s, std::string_view prefix) {
  return s.size() >= prefix.size() && IEq(s.substr(0, prefix.size()), prefix);
}

// A token as it appears in an error message: quoted, at most 40 bytes, anything
// outside printable ASCII shown as \xNN (so binary input cannot garble messages).
std::string Quote(std::string_view s) {
  std::string out = "'";
  size_t n = 0;
  for (unsigned char c : s) {
    if (n++ >= 40) {
      out += "...";
      break;
    }
    if (c >= 0x20 && c < 0x7f) {
      out.push_back(static_cast<char>(c));
    } else {
      out += fmt::format("\\x{:02X}", c);
    }
  }
  out += "'";
  return out;
}

std::string Found(std::string_view token) { return token.empty() ? "end of line" : Quote(token); }

bool IsValidUtf8(std::string_view s) {
  size_t i = 0;
  while (i < s.size()) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    int extra;
    uint32_t cp;
    if (c < 0x80) {
      ++i;
      continue;
    } else if ((c & 0xE0) == 0xC0) {
      extra = 1;
      cp = c & 0x1F;
    } else if ((c & 0xF0) == 0xE0) {
      extra = 2;
      cp = c & 0x0F;
    } else if ((c & 0xF8) == 0xF0) {
      extra = 3;
      cp = c & 0x07;
    } else {
      return false;
    }
    if (i + extra >= s.size()) return false;
    for (int k = 1; k <= extra; ++k) {
      const unsigned char d = static_cast<unsigned char>(s[i + k]);
      if ((d & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (d & 0x3F);
    }
    // Reject overlong forms, surrogates and code points past U+10FFFF.
    if ((extra == 1 && cp < 0x80) || (extra == 2 && cp < 0x800) || (extra == 3 && cp < 0x10000) || cp > 0x10FFFF ||
        (cp >= 0xD800 && cp <= 0xDFFF))
      return false;
    i += extra + 1;
  }
  return true;
}

// The usual motion value ("-12.345678", "0", "1.5e-05"): an optional '-', at most 19
// digits with an optional '.', an optional exponent of at most 3 digits. When the digits
// form an integer m <= 2^53 and the power of ten p has |p| <= 22, m x 10^p is a single
// correctly rounded IEEE operation on two exact doubles (Clinger 1990), i.e. the double
// nearest to the decimal: the value from_chars returns, bit for bit. Returns false for
// anything else (a '+', more digits, a larger power, "inf", not a number at all); the
// caller then asks from_chars, which also decides what is an error.
bool ParsePlainDecimal(const char* p, const char* e, double* out) {
  static constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                      1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  const bool negative = p != e && *p == '-';
  if (negative) ++p;
  uint64_t m = 0;
  int digits = 0, fraction = 0;
  for (; p != e && static_cast<unsigned>(*p - '0') < 10; ++p, ++digits) m = 10 * m + static_cast<unsigned>(*p - '0');
  if (p != e && *p == '.')
    for (++p; p != e && static_cast<unsigned>(*p - '0') < 10; ++p, ++digits, ++fraction)
      m = 10 * m + static_cast<unsigned>(*p - '0');
  if (digits == 0 || digits > 19) return false;
  int exponent = 0;
  if (p != e && (*p == 'e' || *p == 'E')) {
    ++p;
    const bool minus = p != e && *p == '-';
    if (p != e && (*p == '-' || *p == '+')) ++p;
    int n = 0;
    for (; p != e && static_cast<unsigned>(*p - '0') < 10 && n < 4; ++p, ++n) exponent = 10 * exponent + (*p - '0');
    if (n == 0 || n > 3) return false;
    if (minus) exponent = -exponent;
  }
  if (p != e) return false;
  const int p10 = exponent - fraction;
  if (m > (uint64_t{1} << 53) || p10 < -22 || p10 > 22) return false;
  const double v = p10 < 0 ? static_cast<double>(m) / kPow10[-p10] : static_cast<double>(m) * kPow10[p10];
  *out = negative ? -v : v;
  return true;
}

// Parses a whole token as a double (from_chars: locale-independent, no allocation).
// Accepts a leading '+', ".5", "-0", "1e-5"; values that underflow become 0 (or the
// nearest subnormal). Returns false when the token is not exactly one number.
// Non-finite results ("inf", "nan", 1e999) are returned as such; callers reject them.
bool ParseDouble(std::string_view tok, double* out) {
  const char* b = tok.data();
  const char* e = b + tok.size();
  if (ParsePlainDecimal(b, e, out)) return true;
  if (b != e && *b == '+') {
    ++b;
    if (b == e || *b == '-') return false;  // "+-5"
  }
  auto [ptr, ec] = std::from_chars(b, e, *out);
  if (ec == std::errc::result_out_of_range && ptr == e && tok.size() < 128) {
    // Overflow or total underflow: let strtod say which (HUGE_VAL -> rejected as non-finite).
    char buf[128];
    std::memcpy(buf, tok.data(), tok.size());
    buf[tok.size()] = '\0';
    *out = std::strtod(buf, nullptr);
    return true;
  }
  return ec == std::errc() && ptr == e;
}

class Cursor {
 public:
  explicit Cursor(std::string_view text, size_t first_line = 1)
      : p_(text.data()), end_(text.data() + text.size()), line_(first_line) {}

  size_t line() const { return line_; }
  bool AtEnd() const { return p_ == end_; }
  size_t remaining() const { return static_cast<size_t>(end_ - p_); }
  const char*& pos() { return p_; }
  const char* end() const { return end_; }

  // Skips blanks and line ends (LF, CRLF, lone CR), counting lines.
  void SkipSpace() {
    while (p_ != end_) {
      const char c = *p_;
      if (IsBlank(c)) {
        ++p_;
      } else if (c == '\n') {
        ++line_;
        ++p_;
      } else if (c == '\r') {
        ++line_;
        ++p_;
        if (p_ != end_ && *p_ == '\n') ++p_;
      } else {
        break;
      }
    }
  }
  void SkipBlanks() {
    while (p_ != end_ && IsBlank(*p_)) ++p_;
  }
  bool AtEol() const { return p_ == end_ || IsEol(*p_); }

  // Next token on the current line; empty at the end of the line.
  std::string_view TokenOnLine() {
    SkipBlanks();
    const char* b = p_;
    while (p_ != end_ && !IsSpace(*p_)) ++p_;
    return {b, static_cast<size_t>(p_ - b)};
  }
  // Next token, crossing line ends; empty at the end of the text. line() is its line.
  std::string_view Token() {
    SkipSpace();
    return TokenOnLine();
  }
  // The rest of the current line, trimmed of blanks.
  std::string_view RestOfLine() {
    SkipBlanks();
    const char* b = p_;
    while (p_ != end_ && !IsEol(*p_)) ++p_;
    const char* e = p_;
    while (e > b && IsBlank(e[-1])) --e;
    return {b, static_cast<size_t>(e - b)};
  }

 private:
  const char* p_;
  const char* end_;
  size_t line_ = 1;
};

// A motion row that does not read: its line and the message after "line N: ".
struct RowError {
  size_t line = 0;
  std::string message;
};

// One row of row->size() values on the cursor's current line (blanks before it skipped).
std::optional<RowError> ReadRowValues(Cursor& cur, std::vector<double>* row) {
  const int num_channels = static_cast<int>(row->size());
  const size_t row_line = cur.line();
  const char* const end = cur.end();
  const char*& p = cur.pos();
  int count = 0;
  for (;;) {
    while (p != end && IsBlank(*p)) ++p;
    if (p == end || IsEol(*p)) break;
    const char* b = p;
    while (p != end && !IsSpace(*p)) ++p;
    if (count < num_channels) {
      const std::string_view tok(b, static_cast<size_t>(p - b));
      double v;
      if (!ParseDouble(tok, &v))
        return RowError{row_line, "value " + std::to_string(count + 1) + ": expected a number, found " + Quote(tok)};
      if (!std::isfinite(v))
        return RowError{row_line,
                        "value " + std::to_string(count + 1) + ": expected a finite number, found " + Quote(tok)};
      (*row)[count] = v;
    }
    ++count;
  }
  if (count != num_channels)
    return RowError{row_line, "expected " + std::to_string(num_channels) + " values, got " + std::to_string(count)};
  return std::nullopt;
}

// The two endings of the MOTION rows that both parsers (Parser::ParseMotion and
// ParseMotionInChunks) refuse, in the same words: fewer rows than Frames: declared, and
// a row past them (`token`: its start, quoted). frames_line: the Frames: line.
std::string TruncatedMotion(uint64_t frames, size_t frames_line, uint64_t got) {
  return "truncated motion: expected " + std::to_string(frames) + " rows (Frames: on line " +
         std::to_string(frames_line) + "), got " + std::to_string(got);
}
std::string RowPastFrames(uint64_t frames, size_t frames_line, const std::string& token) {
  return "expected end of file after the " + std::to_string(frames) + " rows declared by Frames: (line " +
         std::to_string(frames_line) + "), found another row starting " + token;
}

// Per joint: which columns of a motion row feed it.
struct JointLayout {
  int num_rot = 0;
  std::array<int, 3> rot_axis{};
  std::array<int, 3> rot_col{};
  int num_pos = 0;
  std::array<int, 3> pos_axis{};
  std::array<int, 3> pos_col{};
  int slot = -1;
  EulerOrder order;  // valid when num_rot == 3
};

class Parser {
 public:
  Parser(std::string_view text, std::string_view source, const BvhReadOptions& options)
      : text_(text), source_(source), options_(options), cur_(text) {}

  Result<Motion> Parse();

 private:
  Error Fail(size_t line, const std::string& msg, ErrorCode code = ErrorCode::kParse) const {
    return MakeError(code, "bvh: " + source_ + ": line " + std::to_string(line) + ": " + msg);
  }
  std::string JointRef(int j) const { return "joint " + Quote(joints_[j].name); }

  // After a ROOT/JOINT keyword: reads the name and the opening brace, appends the joint.
  std::optional<Error> StartJoint(std::string_view keyword, size_t keyword_line, int parent);
  std::optional<Error> ParseOffset(size_t line, const char* what, Eigen::Vector3d* out);
  std::optional<Error> ParseChannels(size_t line, int j);
  std::optional<Error> ParseEndSite(size_t line, int j);
  std::optional<Error> ParseHierarchy();
  // The MOTION section: Frames:, Frame Time:, the declared count checked against the
  // limits and the text left, then the rows.
  struct FrameCount {
    uint64_t declared = 0;
    size_t line = 0;
    std::string text;  // as written, cut at 40 characters (for messages)
  };
  std::optional<Error> ParseFrameCount(FrameCount* out);
  std::optional<Error> ParseFrameTime(double* frame_time);
  std::optional<Error> CheckFrameCount(const Skeleton& skeleton, const FrameCount& count) const;
  // One row of row->size() values on the current line; *row_start = where it began.
  std::optional<Error> ReadRow(std::vector<double>* row, const char** row_start);
  Result<Motion> ParseMotion(SkeletonPtr skeleton);
  // The rows in pieces (BvhReadOptions::motion_chunk_bytes), the same result.
  Result<Motion> ParseMotionInChunks(SkeletonPtr skeleton, double frame_time, const FrameCount& count);

  struct Open {
    int joint;
    size_t line;
    bool has_offset = false;
    bool has_channels = false;
    bool has_children = false;
  };

  std::string_view text_;
  std::string source_;
  const BvhReadOptions& options_;
  Cursor cur_;
  std::vector<Joint> joints_;
  std::vector<size_t> joint_line_;
  std::unordered_map<std::string, size_t> name_line_;
  std::vector<Open> stack_;
  size_t hierarchy_line_ = 1;
};

std::optional<Error> Parser::StartJoint(std::string_view keyword, size_t keyword_line, int parent) {
  std::string_view name = cur_.RestOfLine();
  bool brace_on_line = false;
  if (!name.empty() && name.back() == '{') {  // "JOINT Neck {"
    brace_on_line = true;
    name.remove_suffix(1);
    while (!name.empty() && IsBlank(name.back())) name.remove_suffix(1);
  }
  if (name.empty())
    return Fail(keyword_line, "expected a joint name after '" + std::string(keyword) + "', found " +
                                  (brace_on_line ? std::string("'{'") : std::string("end of line")));
  if (name.back() == '{')  // "JOINT c{{": a name ending in '{' could not be written back unambiguously
    return Fail(keyword_line, "joint name " + Quote(name) + " ends in '{'");
  for (unsigned char c : name)
    if (c < 0x20 || c == 0x7f)
      return Fail(keyword_line, "joint name " + Quote(name) + " contains a control character");
  if (!IsValidUtf8(name)) return Fail(keyword_line, "joint name " + Quote(name) + " is not valid UTF-8");
  if (static_cast<int>(joints_.size()) >= options_.max_joints)
    return Fail(keyword_line,
                "more joints than the limit of " + std::to_string(options_.max_joints) + " (BvhReadOptions::max_joints)",
                ErrorCode::kInvalidArgument);
  std::string name_str(name);
  auto [it, inserted] = name_line_.emplace(name_str, keyword_line);
  if (!inserted)
    return Fail(keyword_line, "duplicate joint name " + Quote(name) + " (first defined on line " +
                                  std::to_string(it->second) + "); joint names must be unique");
  if (!brace_on_line) {
    std::string_view tok = cur_.Token();
    if (tok != "{")
      return Fail(cur_.line(), "expected '{' after " + std::string(keyword) + " " + Quote(name) + ", found " +
                                   (tok.empty() ? std::string("end of file") : Quote(tok)));
  }
  Joint joint;
  joint.name = std::move(name_str);
  joint.parent = parent;
  joints_.push_back(std::move(joint));
  joint_line_.push_back(keyword_line);
  stack_.push_back(Open{static_cast<int>(joints_.size()) - 1, keyword_line});
  return std::nullopt;
}

std::optional<Error> Parser::ParseOffset(size_t line, const char* what, Eigen::Vector3d* out) {
  int count = 0;
  for (std::string_view tok = cur_.TokenOnLine(); !tok.empty(); tok = cur_.TokenOnLine(), ++count) {
    if (count >= 3) continue;  // counted below for the message
    double v;
    if (!ParseDouble(tok, &v))
      return Fail(line, std::string(what) + ": expected a number, found " + Quote(tok));
    if (!std::isfinite(v)) return Fail(line, std::string(what) + ": expected a finite number, found " + Quote(tok));
    (*out)[count] = v;
  }
  if (count != 3)
    return Fail(line, std::string(what) + ": expected 3 numbers, got " + std::to_string(count));
  return std::nullopt;
}

std::optional<Error> Parser::ParseChannels(size_t line, int j) {
  std::string_view count_tok = cur_.TokenOnLine();
  int n = -1;
  if (!count_tok.empty()) {
    auto [ptr, ec] = std::from_chars(count_tok.data(), count_tok.data() + count_tok.size(), n);
    if (ec != std::errc() || ptr != count_tok.data() + count_tok.size()) n = -1;
  }
  if (n < 0 || n > 6)
    return Fail(line, "CHANNELS: expected a channel count 0..6, found " + Found(count_tok));
  std::vector<Channel>& channels = joints_[j].channels;
  bool seen[6] = {false, false, false, false, false, false};
  int listed = 0;
  for (std::string_view tok = cur_.TokenOnLine(); !tok.empty(); tok = cur_.TokenOnLine(), ++listed) {
    if (listed >= 6) continue;  // more than any valid count: only counted
    static constexpr Channel kAll[6] = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                                        Channel::kXrotation, Channel::kYrotation, Channel::kZrotation};
    int found = -1;
    for (int k = 0; k < 6; ++k)
      if (IEq(tok, ChannelName(kAll[k]))) found = k;
    if (found < 0)
      return Fail(line, "CHANNELS: expected a channel name (Xposition, Yposition, Zposition, Xrotation, "
                        "Yrotation, Zrotation), found " + Quote(tok));
    if (seen[found])
      return Fail(line, "CHANNELS: channel " + std::string(ChannelName(kAll[found])) + " listed twice for " +
                            JointRef(j));
    seen[found] = true;
    channels.push_back(kAll[found]);
  }
  if (listed != n)
    return Fail(line, "CHANNELS: expected " + std::to_string(n) + " channel names (as the count says), got " +
                          std::to_string(listed));
  return std::nullopt;
}

std::optional<Error> Parser::ParseEndSite(size_t line, int j) {
  std::string_view site = cur_.TokenOnLine();
  if (!IEq(site, "Site")) return Fail(line, "expected 'End Site', found 'End' followed by " + Found(site));
  if (joints_[j].end_site)
    return Fail(line, JointRef(j) + " has a second End Site; only one per joint is supported");
  std::string_view tok = cur_.Token();
  if (tok != "{")
    return Fail(cur_.line(), "expected '{' after 'End Site', found " + (tok.empty() ? "end of file" : Quote(tok)));
  tok = cur_.Token();
  if (!IEq(tok, "OFFSET"))
    return Fail(cur_.line(), "expected 'OFFSET' in the End Site of " + JointRef(j) + ", found " +
                                 (tok.empty() ? "end of file" : Quote(tok)));
  Eigen::Vector3d offset;
  if (auto err = ParseOffset(cur_.line(), "End Site OFFSET", &offset)) return err;
  tok = cur_.Token();
  if (tok != "}")
    return Fail(cur_.line(), "expected '}' to close the End Site of " + JointRef(j) + " (opened on line " +
                                 std::to_string(line) + "), found " + (tok.empty() ? "end of file" : Quote(tok)));
  joints_[j].end_site = offset;
  return std::nullopt;
}

std::optional<Error> Parser::ParseHierarchy() {
  std::string_view tok = cur_.Token();
  if (tok.empty()) return Fail(cur_.line(), "expected 'HIERARCHY', found end of file (the input is empty)");
  if (!IEq(tok, "HIERARCHY")) return Fail(cur_.line(), "expected 'HIERARCHY', found " + Quote(tok));
  hierarchy_line_ = cur_.line();
  tok = cur_.Token();
  if (!IEq(tok, "ROOT"))
    return Fail(cur_.line(), "expected 'ROOT', found " + (tok.empty() ? "end of file" : Quote(tok)));
  if (auto err = StartJoint("ROOT", cur_.line(), -1)) return err;

  // Iterative (explicit stack), so deep nesting in hostile input cannot overflow the C++ stack.
  while (!stack_.empty()) {
    Open& top = stack_.back();
    const int j = top.joint;
    tok = cur_.Token();
    const size_t line = cur_.line();
    if (tok == "}") {
      if (!top.has_offset) return Fail(line, "expected 'OFFSET' in " + JointRef(j) + ", found '}'");
      stack_.pop_back();
    } else if (IEq(tok, "OFFSET")) {
      if (top.has_offset) return Fail(line, "second OFFSET in " + JointRef(j));
      if (top.has_children)
        return Fail(line, "OFFSET of " + JointRef(j) + " must come before its JOINT / End Site children");
      top.has_offset = true;
      if (auto err = ParseOffset(line, "OFFSET", &joints_[j].offset)) return err;
    } else if (IEq(tok, "CHANNELS")) {
      if (top.has_channels) return Fail(line, "second CHANNELS in " + JointRef(j));
      if (top.has_children)
        return Fail(line, "CHANNELS of " + JointRef(j) + " must come before its JOINT / End Site children");
      top.has_channels = true;
      if (auto err = ParseChannels(line, j)) return err;
    } else if (IEq(tok, "JOINT") || IEq(tok, "End")) {
      if (!top.has_offset)
        return Fail(line, "expected 'OFFSET' in " + JointRef(j) + " before its children, found " + Quote(tok));
      top.has_children = true;
      if (IEq(tok, "End")) {
        if (auto err = ParseEndSite(line, j)) return err;
      } else {
        if (auto err = StartJoint("JOINT", line, j)) return err;  // invalidates `top`
      }
    } else if (tok.empty() || IEq(tok, "MOTION") || IEq(tok, "ROOT")) {
      return Fail(line, "expected '}' to close " + JointRef(j) + " (opened on line " +
                            std::to_string(joint_line_[j]) + "), found " + (tok.empty() ? "end of file" : Quote(tok)));
    } else {
      return Fail(line, "expected 'OFFSET', 'CHANNELS', 'JOINT', 'End Site' or '}' in " + JointRef(j) + ", found " +
                            Quote(tok));
    }
  }
  return std::nullopt;
}

// Column layout per joint: which values of a motion row feed its rotation and position.
std::vector<JointLayout> ColumnLayout(const Skeleton& sk) {
  std::vector<JointLayout> layout(sk.num_joints());
  int col = 0;
  for (int j = 0; j < sk.num_joints(); ++j) {
    JointLayout& L = layout[j];
    for (Channel c : sk.joint(j).channels) {
      if (IsRotation(c)) {
        L.rot_axis[L.num_rot] = ChannelAxis(c);
        L.rot_col[L.num_rot++] = col++;
      } else {
        L.pos_axis[L.num_pos] = ChannelAxis(c);
        L.pos_col[L.num_pos++] = col++;
      }
    }
    L.slot = sk.translation_slot(j);
    if (L.num_rot == 3) L.order.axes = L.rot_axis;
  }
  return layout;
}

// One row's values (degrees, file units) as the pose's local rotations and translations.
void RowToPose(const Skeleton& sk, const std::vector<JointLayout>& layout, const std::vector<double>& row, Pose* pose) {
  for (int j = 0; j < sk.num_joints(); ++j) {
    const JointLayout& L = layout[j];
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    if (L.num_rot == 3) {
      q = EulerToQuaternion(Eigen::Vector3d(row[L.rot_col[0]] * kDegToRad, row[L.rot_col[1]] * kDegToRad,
                                            row[L.rot_col[2]] * kDegToRad),
                            L.order);
    } else {
      for (int k = 0; k < L.num_rot; ++k)
        q = q * Eigen::Quaterniond(Eigen::AngleAxisd(row[L.rot_col[k]] * kDegToRad,
                                                     Eigen::Vector3d::Unit(L.rot_axis[k])));
    }
    pose->rotations[j] = q;
    if (L.slot >= 0) {
      Eigen::Vector3d& t = pose->translations[L.slot];
      t = sk.joint(j).offset;  // an axis without a position channel keeps OFFSET
      for (int k = 0; k < L.num_pos; ++k) t[L.pos_axis[k]] = row[L.pos_col[k]];
    }
  }
}

std::optional<Error> Parser::ParseFrameCount(FrameCount* out) {
  // Frames: n
  std::string_view tok = cur_.Token();
  const size_t frames_line = cur_.line();
  out->line = frames_line;
  std::string_view value;
  if (IEq(tok, "Frames:")) {
    value = cur_.TokenOnLine();
  } else if (IStartsWith(tok, "Frames:")) {
    value = tok.substr(7);  // "Frames:317"
  } else {
    return Fail(frames_line, "expected 'Frames:', found " + (tok.empty() ? "end of file" : Quote(tok)));
  }
  if (value.empty()) return Fail(frames_line, "Frames: expected the number of frames, found end of line");
  out->text = value.size() <= 40 ? std::string(value) : std::string(value.substr(0, 40)) + "...";
  uint64_t declared = 0;
  {
    const char* b = value.data();
    const char* e = b + value.size();
    if (*b == '+') ++b;
    auto [ptr, ec] = std::from_chars(b, e, declared);
    const bool digits_only = b != e && *b >= '0' && *b <= '9' && ptr == e;
    if (!digits_only || (ec != std::errc() && ec != std::errc::result_out_of_range))
      return Fail(frames_line, "Frames: expected a non-negative integer, got " + Quote(value));
    if (ec == std::errc::result_out_of_range) declared = UINT64_MAX;
  }
  if (std::string_view extra = cur_.TokenOnLine(); !extra.empty())
    return Fail(frames_line, "Frames: expected one number, found an extra " + Quote(extra));
  out->declared = declared;
  return std::nullopt;
}

std::optional<Error> Parser::ParseFrameTime(double* frame_time) {
  // Frame Time: t
  std::string_view tok = cur_.Token();
  const size_t time_line = cur_.line();
  if (!IEq(tok, "Frame"))
    return Fail(time_line, "expected 'Frame Time:', found " + (tok.empty() ? "end of file" : Quote(tok)));
  tok = cur_.TokenOnLine();
  std::string_view value;
  if (IEq(tok, "Time:")) {
    value = cur_.TokenOnLine();
  } else if (IStartsWith(tok, "Time:")) {
    value = tok.substr(5);
  } else {
    return Fail(time_line, "expected 'Frame Time:', found 'Frame' followed by " + Found(tok));
  }
  if (value.empty()) return Fail(time_line, "Frame Time: expected seconds per frame, found end of line");
  if (!ParseDouble(value, frame_time) || !std::isfinite(*frame_time) || *frame_time <= 0)
    return Fail(time_line, "Frame Time: expected a positive finite number of seconds, got " + Quote(value));
  if (std::string_view extra = cur_.TokenOnLine(); !extra.empty())
    return Fail(time_line, "Frame Time: expected one number, found an extra " + Quote(extra));
  return std::nullopt;
}

std::optional<Error> Parser::CheckFrameCount(const Skeleton& skeleton, const FrameCount& count) const {
  // Bounds on the declared count before anything is allocated from it.
  const uint64_t declared = count.declared;
  const size_t frames_line = count.line;
  const std::string& frames_text = count.text;
  const int num_channels = skeleton.num_channels();
  const uint64_t remaining = cur_.remaining();
  if (declared > static_cast<uint64_t>(std::max(0, options_.max_frames)))
    return Fail(frames_line,
                "Frames: " + frames_text + " is more than the limit of " + std::to_string(options_.max_frames) +
                    " (BvhReadOptions::max_frames)",
                ErrorCode::kInvalidArgument);
  if (num_channels > 0) {
    // A row of c values needs at least 2c bytes (value + separator or line end).
    const uint64_t capacity = (remaining + 1) / (2 * static_cast<uint64_t>(num_channels));
    if (declared > capacity)
      return Fail(frames_line, "Frames: " + frames_text + " rows of " + std::to_string(num_channels) +
                                   " values cannot fit in the remaining " + std::to_string(remaining) +
                                   " bytes (at most " + std::to_string(capacity) + " rows)");
  }
  // Joints without channels cost memory per frame that no text pays for: allow up to 4
  // per channel, or 2^20 such joint-frames in all (a rule on the skeleton and Frames:
  // only, so that whatever FormatBvh writes reads back).
  uint64_t unbacked = 0;
  for (int j = 0; j < skeleton.num_joints(); ++j) unbacked += skeleton.joint(j).channels.empty();
  if (unbacked > 4 * static_cast<uint64_t>(num_channels) && declared * unbacked > (uint64_t{1} << 20))
    return Fail(frames_line, "Frames: " + frames_text + " frames x " + std::to_string(unbacked) +
                                 " joints without channels is more than the limit of 2^20 joint-frames "
                                 "(allowed when a skeleton has at most 4 channel-less joints per channel)",
                ErrorCode::kInvalidArgument);
  return std::nullopt;
}

std::optional<Error> Parser::ReadRow(std::vector<double>* row, const char** row_start) {
  *row_start = cur_.pos();
  if (auto err = ReadRowValues(cur_, row)) return Fail(err->line, err->message);
  return std::nullopt;
}

// ---- The MOTION rows in pieces (BvhReadOptions::motion_chunk_bytes).

// Whole lines [begin, end) of the motion text; first_row / first_line from the pieces
// before it (row = a line holding anything but blanks; line ends: LF, CRLF, lone CR).
struct MotionChunk {
  const char* begin = nullptr;
  const char* end = nullptr;
  uint64_t rows = 0;  // counting pass
  uint64_t eols = 0;
  uint64_t first_row = 0;
  size_t first_line = 0;
  std::optional<RowError> error;  // parsing pass: the piece's first bad row before row `frames`
  std::optional<RowError> extra;  // parsing pass: row `frames` (one past the last declared), if here
};

// Cuts [b, e) into pieces of about chunk_bytes (>= 1), each ending just past a line
// end and never between the CR and LF of a CRLF (so the pieces' line counts add up).
std::vector<MotionChunk> SplitAtLineEnds(const char* b, const char* e, size_t chunk_bytes) {
  std::vector<MotionChunk> chunks;
  for (const char* start = b; start != e;) {
    const char* cut = static_cast<size_t>(e - start) > chunk_bytes ? start + chunk_bytes : e;
    while (cut != e && !(IsEol(cut[-1]) && !(cut[-1] == '\r' && *cut == '\n'))) ++cut;
    MotionChunk c;
    c.begin = start;
    c.end = cut;
    chunks.push_back(c);
    start = cut;
  }
  return chunks;
}

// The first `ch` in [p, e), or e.
const char* FindOrEnd(const char* p, const char* e, char ch) {
  const void* hit = std::memchr(p, ch, static_cast<size_t>(e - p));
  return hit ? static_cast<const char*>(hit) : e;
}

// The counting pass: rows and line ends of one piece, as Cursor counts them. Line ends
// are found with memchr (each byte looked at once: the next LF and the next CR are kept
// until passed); a line is a row when anything but blanks precedes its end.
void CountRows(MotionChunk* c) {
  const char* const e = c->end;
  const char* p = c->begin;
  const char* lf = FindOrEnd(p, e, '\n');
  const char* cr = FindOrEnd(p, e, '\r');
  for (;;) {
    if (lf < p) lf = FindOrEnd(p, e, '\n');
    if (cr < p) cr = FindOrEnd(p, e, '\r');
    const char* const line_end = std::min(lf, cr);
    const char* q = p;
    while (q != line_end && IsBlank(*q)) ++q;
    c->rows += q != line_end;
    if (line_end == e) return;
    ++c->eols;
    p = line_end + 1;
    if (*line_end == '\r' && p != e && *p == '\n') ++p;  // CRLF: one line end
  }
}

// The parsing pass: the piece's rows into frames first_row.. of *motion (rows from
// `frames` on are not read: the first of them is the piece's `extra`).
void ParseChunkRows(const Skeleton& sk, const std::vector<JointLayout>& layout, uint64_t frames, MotionChunk* c,
                    Motion* motion) {
  Cursor cur(std::string_view(c->begin, static_cast<size_t>(c->end - c->begin)), c->first_line);
  std::vector<double> row(sk.num_channels());
  Pose pose;
  pose.rotations.resize(sk.num_joints());
  pose.translations.resize(sk.translated_joints().size());
  for (uint64_t g = c->first_row;; ++g) {
    cur.SkipSpace();
    if (cur.AtEnd()) return;
    if (g >= frames) {
      const size_t line = cur.line();
      c->extra = RowError{line, Quote(cur.TokenOnLine())};
      return;
    }
    if (auto err = ReadRowValues(cur, &row)) {
      c->error = std::move(err);
      return;
    }
    RowToPose(sk, layout, row, &pose);
    motion->SetPose(static_cast<int>(g), pose);
  }
}

Result<Motion> Parser::ParseMotionInChunks(SkeletonPtr skeleton, double frame_time, const FrameCount& count) {
  const uint64_t frames = count.declared;
  const std::vector<JointLayout> layout = ColumnLayout(*skeleton);
  std::vector<MotionChunk> chunks = SplitAtLineEnds(cur_.pos(), cur_.end(), options_.motion_chunk_bytes);
  auto run = [&](const std::function<void(size_t)>& task) {
    if (options_.run_tasks) {
      options_.run_tasks(chunks.size(), task);
    } else {
      for (size_t i = 0; i < chunks.size(); ++i) task(i);
    }
  };
  run([&](size_t i) { CountRows(&chunks[i]); });
  uint64_t rows = 0;
  size_t line = cur_.line();
  for (MotionChunk& c : chunks) {
    c.first_row = rows;
    c.first_line = line;
    rows += c.rows;
    line += c.eols;
  }
  // Frames are allocated for rows that are there (at most `frames`, which fit the bound).
  Motion motion(skeleton, frame_time, static_cast<int>(std::min(rows, frames)));
  run([&](size_t i) { ParseChunkRows(*skeleton, layout, frames, &chunks[i], &motion); });
  for (const MotionChunk& c : chunks) {
    if (c.error) return Fail(c.error->line, c.error->message);
    if (c.extra) return Fail(c.extra->line, RowPastFrames(frames, count.line, c.extra->message));
  }
  if (rows < frames) return Fail(line, TruncatedMotion(frames, count.line, rows));
  return motion;
}

Result<Motion> Parser::ParseMotion(SkeletonPtr skeleton) {
  FrameCount count;
  if (auto err = ParseFrameCount(&count)) return *err;
  double frame_time = 0;
  if (auto err = ParseFrameTime(&frame_time)) return *err;
  if (auto err = CheckFrameCount(*skeleton, count)) return *err;
  const int frames = static_cast<int>(count.declared);
  const size_t frames_line = count.line;
  const std::string& frames_text = count.text;
  const int num_channels = skeleton->num_channels();

  const Skeleton& sk = *skeleton;  // `skeleton` stays alive until the Motion holds it
  const std::vector<JointLayout> layout = ColumnLayout(sk);

  // The frame array grows as rows arrive (never from Frames: alone): reserved
  // from the first row's length for the text that is left, grown by half when a
  // longer-than-estimated tail needs more. Its size may not pass
  // max(max_memory_ratio x the input's size, memory_floor_bytes).
  const int nj = sk.num_joints();
  const int ns = static_cast<int>(sk.translated_joints().size());
  const uint64_t frame_bytes = static_cast<uint64_t>(nj) * sizeof(Eigen::Quaterniond) +
                               static_cast<uint64_t>(ns) * sizeof(Eigen::Vector3d);
  const double budget = std::max(options_.max_memory_ratio * static_cast<double>(text_.size()),
                                 static_cast<double>(options_.memory_floor_bytes));
  auto over_budget = [&](uint64_t rows) { return static_cast<double>(rows) * static_cast<double>(frame_bytes) > budget; };
  Motion motion(skeleton, frame_time, 0);
  if (num_channels == 0) {
    cur_.SkipSpace();
    if (!cur_.AtEnd())
      return Fail(cur_.line(), "expected no motion values (the hierarchy has no channels), found " +
                                   Quote(cur_.TokenOnLine()));
    if (over_budget(static_cast<uint64_t>(frames)))
      return Fail(frames_line,
                  "Frames: " + frames_text + " frames of a skeleton without channels would take " +
                      std::to_string(static_cast<uint64_t>(frames) * frame_bytes) + " bytes, more than " +
                      std::to_string(static_cast<uint64_t>(budget)) + " (BvhReadOptions::max_memory_ratio)",
                  ErrorCode::kInvalidArgument);
    return Motion(std::move(skeleton), frame_time, frames);
  }
  if (options_.motion_chunk_bytes > 0 && cur_.remaining() > options_.motion_chunk_bytes &&
      !over_budget(static_cast<uint64_t>(frames)))
    return ParseMotionInChunks(std::move(skeleton), frame_time, count);

  Pose pose;
  pose.rotations.resize(nj);
  pose.translations.resize(ns);
  std::vector<double> row(num_channels);
  const char* const end = cur_.end();
  int reserved = 0;
  uint64_t row_bytes = 1;
  for (int f = 0; f < frames; ++f) {
    cur_.SkipSpace();  // blank lines between rows are allowed
    if (cur_.AtEnd()) return Fail(cur_.line(), TruncatedMotion(frames, frames_line, f));
    const size_t row_line = cur_.line();
    const char* row_start = nullptr;
    if (auto err = ReadRow(&row, &row_start)) return *err;
    const char* const p = cur_.pos();
    if (f == 0) row_bytes = static_cast<uint64_t>(p - row_start) + 1;
    if (f == reserved) {
      const uint64_t left = static_cast<uint64_t>(end - p) / row_bytes + 1;
      uint64_t want = f == 0 ? left + 1 : std::max<uint64_t>(static_cast<uint64_t>(reserved) / 2, 1) + reserved;
      want = std::min<uint64_t>(want, static_cast<uint64_t>(frames));
      if (over_budget(want)) {
        // Grow only as far as the budget allows; a row past it is refused below.
        want = std::max<uint64_t>(static_cast<uint64_t>(f) + 1, static_cast<uint64_t>(budget / frame_bytes));
        if (over_budget(static_cast<uint64_t>(f) + 1))
          return Fail(row_line, "the motion data would take more than " +
                                    std::to_string(static_cast<uint64_t>(budget)) + " bytes (" +
                                    std::to_string(frame_bytes) + " per frame) for " +
                                    std::to_string(text_.size()) +
                                    " bytes of text (BvhReadOptions::max_memory_ratio)",
                      ErrorCode::kInvalidArgument);
      }
      reserved = static_cast<int>(want);
      motion.Reserve(reserved);
    }

    RowToPose(sk, layout, row, &pose);
    motion.AppendPose(pose);
  }
  cur_.SkipSpace();
  if (!cur_.AtEnd()) return Fail(cur_.line(), RowPastFrames(frames, frames_line, Quote(cur_.TokenOnLine())));
  return motion;
}

Result<Motion> Parser::Parse() {
  if (text_.size() > options_.max_bytes)
    return MakeError(ErrorCode::kInvalidArgument, "bvh: " + source_ + ": input too large: expected at most " +
                                                      std::to_string(options_.max_bytes) + " bytes, got " +
                                                      std::to_string(text_.size()));
  if (text_.substr(0, 3) == "\xEF\xBB\xBF") {  // UTF-8 byte order mark
    const char*& p = cur_.pos();
    p += 3;
  }
  if (auto err = ParseHierarchy()) return *err;

  std::string_view tok = cur_.Token();
  if (IEq(tok, "ROOT")) {
    std::string_view name = cur_.RestOfLine();
    return Fail(cur_.line(), "second ROOT " + Quote(name) + ": only one skeleton per file is supported");
  }
  if (!IEq(tok, "MOTION"))
    return Fail(cur_.line(), "expected 'MOTION' after the hierarchy, found " +
                                 (tok.empty() ? std::string("end of file") : Quote(tok)));

  auto skeleton = Skeleton::Create(std::move(joints_));
  if (!skeleton.ok())
    return Fail(hierarchy_line_, "invalid hierarchy: " + skeleton.error().message);
  return ParseMotion(std::make_shared<const Skeleton>(std::move(skeleton).value()));
}

}  // namespace

Result<Motion> ParseBvh(std::string_view text, std::string_view source_name, const BvhReadOptions& options) {
  Parser parser(text, source_name, options);
  return parser.Parse();
}

Result<Motion> ReadBvhFile(const std::filesystem::path& path, const BvhReadOptions& options) {
  auto text = ReadFileToString(path, options.max_bytes);
  if (!text.ok()) return MakeError(text.error().code, "bvh: " + text.error().message);
  auto motion = ParseBvh(text.value(), path.filename().string(), options);
  if (motion.ok()) motion->set_name(path.stem().string());
  return motion;
}

}  // namespace mg::core
