#include "graph/graph_file.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <optional>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

#include "core/file_io.h"
#include "graph/feature_search.h"

namespace mg::graph {
namespace {

constexpr char kMagic[8] = {'M', 'O', 'G', 'R', 'A', 'P', 'H', '\0'};

constexpr uint32_t Tag(const char (&s)[5]) {
  return uint32_t(uint8_t(s[0])) | uint32_t(uint8_t(s[1])) << 8 | uint32_t(uint8_t(s[2])) << 16 |
         uint32_t(uint8_t(s[3])) << 24;
}
constexpr uint32_t kTagParams = Tag("PARM");
constexpr uint32_t kTagSkeleton = Tag("SKEL");
constexpr uint32_t kTagClips = Tag("CLIP");
constexpr uint32_t kTagTransitions = Tag("TRAN");
constexpr uint32_t kTagStats = Tag("STAT");
constexpr uint32_t kTagFeatures = Tag("FEAT");  // motion-matching features, optional (feature_database.h)
constexpr uint32_t kFeaturesVersion = 1;
constexpr uint32_t kTagLayout = Tag("LAYO");  // optional: body facts + source layout
constexpr uint32_t kTagSourceFrames = Tag("SRCF");  // optional: each piece's length in source frames
constexpr uint32_t kTagBlendWindows = Tag("BLEN");  // optional: per-transition blend windows (absent: all k)

// Plausibility bounds on stored numbers, far beyond any real data, so that sums and
// products derived from them (FK, path lengths, blends) stay finite.
constexpr double kMaxCoordinate = 1e12;  // file units (1e12 mm = 10^6 km)
constexpr double kMaxAngle = 1e3;        // radians (alignment angles are in [-pi, pi])
// MotionGraph::Build stores window_frames floor samples (~50 bytes each with the search
// tables) per transition. Files this program writes have well under 0.1 transition
// samples per payload byte (frame data dominates: ~700 bytes per frame for 21 joints);
// 2 per byte always admits windows up to 88 frames and keeps the graph's memory within
// ~100x the file size. (A crafted 1.6 MB file with 20000 transitions of 900-frame
// windows used to load into 0.94 GB.)
constexpr size_t kMaxSamplesPerByte = 2;

std::string TagName(uint32_t tag) {
  std::string s;
  for (int b = 0; b < 4; ++b) {
    const char c = static_cast<char>((tag >> (8 * b)) & 0xff);
    s += (c >= 0x20 && c < 0x7f) ? c : '?';
  }
  return s;
}

// ---------------------------------------------------------------- encoding

// Little-endian, whatever the host: on a little-endian host a value is appended
// with one memcpy (the cmu/ graph's 21 MB took 0.4-0.5 s byte by byte).
class Writer {
 public:
  void U8(uint8_t v) { buf_.push_back(static_cast<char>(v)); }
  void U32(uint32_t v) { Put(v); }
  void U64(uint64_t v) { Put(v); }
  void I32(int32_t v) { U32(static_cast<uint32_t>(v)); }
  void I64(int64_t v) { U64(static_cast<uint64_t>(v)); }
  void F32(float v) { U32(std::bit_cast<uint32_t>(v)); }
  void F64(double v) { U64(std::bit_cast<uint64_t>(v)); }
  void Str(std::string_view s) {
    U32(static_cast<uint32_t>(s.size()));
    buf_.append(s.data(), s.size());
  }
  void Bytes(std::string_view s) { buf_.append(s.data(), s.size()); }
  void Reserve(size_t more) { buf_.reserve(buf_.size() + more); }
  void Section(uint32_t tag, const Writer& content) {
    U32(tag);
    U64(content.buf_.size());
    buf_.append(content.buf_);
  }
  // A section encoded in place (no copy of a large body): encode(*this) appends the body.
  template <class Encode>
  void SectionInPlace(uint32_t tag, const Encode& encode) {
    U32(tag);
    const size_t at = buf_.size();
    U64(0);
    encode(*this);
    PatchU64(at, buf_.size() - at - 8);
  }
  void PatchU64(size_t at, uint64_t v) {
    Writer w;
    w.U64(v);
    buf_.replace(at, 8, w.buf_);
  }
  size_t size() const { return buf_.size(); }
  std::string& str() { return buf_; }
  const std::string& str() const { return buf_; }

 private:
  template <class T>
  void Put(T v) {
    char bytes[sizeof(T)];
    if constexpr (std::endian::native == std::endian::little) {
      std::memcpy(bytes, &v, sizeof(T));
    } else {
      for (size_t b = 0; b < sizeof(T); ++b) bytes[b] = static_cast<char>((v >> (8 * b)) & 0xff);
    }
    buf_.append(bytes, sizeof(T));
  }
  std::string buf_;
};

// Key/value records (see graph_file.h).
enum KvType : uint8_t { kI64 = 0, kF64 = 1, kStr = 2, kStrList = 3, kF64List = 4 };

class KvWriter {
 public:
  void I64(std::string_view k, int64_t v) { Key(k, kI64).I64(v); }
  void F64(std::string_view k, double v) { Key(k, kF64).F64(v); }
  void Str(std::string_view k, std::string_view v) { Key(k, kStr).Str(v); }
  void StrList(std::string_view k, const std::vector<std::string>& v) {
    Writer& w = Key(k, kStrList);
    w.U32(static_cast<uint32_t>(v.size()));
    for (const auto& s : v) w.Str(s);
  }
  void F64List(std::string_view k, const std::vector<double>& v) {
    Writer& w = Key(k, kF64List);
    w.U32(static_cast<uint32_t>(v.size()));
    for (double d : v) w.F64(d);
  }
  Writer Finish() const {
    Writer out;
    out.U32(count_);
    out.Bytes(body_.str());
    return out;
  }

 private:
  Writer& Key(std::string_view k, KvType t) {
    ++count_;
    body_.Str(k);
    body_.U8(t);
    return body_;
  }
  Writer body_;
  uint32_t count_ = 0;
};

// ---------------------------------------------------------------- decoding

// Bounded reader: every read checks the remaining bytes; the first failure sticks
// (later reads return zeros) and is reported by error().
class Reader {
 public:
  explicit Reader(std::string_view data) : data_(data) {}
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  size_t remaining() const { return data_.size() - pos_; }
  void Fail(std::string msg) {
    if (error_.empty()) error_ = std::move(msg);
  }

  uint8_t U8() { return static_cast<uint8_t>(Take(1)[0]); }
  uint32_t U32() {
    const char* p = Take(4);
    uint32_t v = 0;
    for (int b = 0; b < 4; ++b) v |= uint32_t(uint8_t(p[b])) << (8 * b);
    return v;
  }
  uint64_t U64() {
    const char* p = Take(8);
    uint64_t v = 0;
    for (int b = 0; b < 8; ++b) v |= uint64_t(uint8_t(p[b])) << (8 * b);
    return v;
  }
  int32_t I32() { return static_cast<int32_t>(U32()); }
  int64_t I64() { return static_cast<int64_t>(U64()); }
  float F32() { return std::bit_cast<float>(U32()); }
  double F64() { return std::bit_cast<double>(U64()); }
  std::string Str(size_t max_len = size_t{1} << 20) {
    const uint32_t n = U32();
    if (!ok()) return {};
    if (n > max_len) {
      Fail("string of " + std::to_string(n) + " bytes, expected at most " + std::to_string(max_len));
      return {};
    }
    const char* p = Take(n);
    return ok() ? std::string(p, n) : std::string();
  }
  std::string_view View(size_t n) {
    const char* p = Take(n);
    return ok() ? std::string_view(p, n) : std::string_view();
  }
  // A count of items that each take at least min_item_bytes: refused when the remaining
  // bytes cannot hold them, so no allocation ever exceeds the input.
  size_t Count(const char* what, size_t min_item_bytes) {
    const uint32_t n = U32();
    if (!ok()) return 0;
    if (min_item_bytes > 0 && n > remaining() / min_item_bytes) {
      Fail(std::string(what) + ": count " + std::to_string(n) + " needs at least " +
           std::to_string(static_cast<unsigned long long>(n) * min_item_bytes) + " bytes, " +
           std::to_string(remaining()) + " left");
      return 0;
    }
    return n;
  }

 private:
  static constexpr char kZeros[8] = {};
  const char* Take(size_t n) {
    if (!ok()) return kZeros;
    if (n > remaining()) {
      Fail("truncated: needs " + std::to_string(n) + " more bytes, " + std::to_string(remaining()) + " left");
      return n <= sizeof(kZeros) ? kZeros : nullptr;
    }
    const char* p = data_.data() + pos_;
    pos_ += n;
    return p;
  }
  std::string_view data_;
  size_t pos_ = 0;
  std::string error_;
};

struct KvValue {
  uint8_t type = kI64;
  int64_t i = 0;
  double f = 0;
  std::string s;
  std::vector<std::string> strs;
  std::vector<double> nums;
};

class KvMap {
 public:
  static std::optional<KvMap> Parse(Reader& r) {
    KvMap m;
    const size_t n = r.Count("records", 5);
    for (size_t q = 0; q < n && r.ok(); ++q) {
      std::string key = r.Str(256);
      KvValue v;
      v.type = r.U8();
      switch (v.type) {
        case kI64: v.i = r.I64(); break;
        case kF64: v.f = r.F64(); break;
        case kStr: v.s = r.Str(); break;
        case kStrList: {
          const size_t c = r.Count("string list", 4);
          for (size_t k = 0; k < c && r.ok(); ++k) v.strs.push_back(r.Str());
          break;
        }
        case kF64List: {
          const size_t c = r.Count("number list", 8);
          for (size_t k = 0; k < c && r.ok(); ++k) v.nums.push_back(r.F64());
          break;
        }
        default: r.Fail("record '" + key + "': unknown type " + std::to_string(v.type)); break;
      }
      if (r.ok()) m.values_[std::move(key)] = std::move(v);
    }
    if (!r.ok()) return std::nullopt;
    return m;
  }
  // Typed lookups: a missing key leaves *out unchanged; a key of the wrong type is an error.
  void Get(std::string_view k, int64_t* out) { Fetch(k, kI64, [&](const KvValue& v) { *out = v.i; }); }
  void Get(std::string_view k, int* out) {
    Fetch(k, kI64, [&](const KvValue& v) {
      if (v.i < INT32_MIN || v.i > INT32_MAX) error_ = std::string(k) + ": " + std::to_string(v.i) + " out of range";
      else *out = static_cast<int>(v.i);
    });
  }
  void Get(std::string_view k, long long* out) { Fetch(k, kI64, [&](const KvValue& v) { *out = v.i; }); }
  void Get(std::string_view k, bool* out) { Fetch(k, kI64, [&](const KvValue& v) { *out = v.i != 0; }); }
  void Get(std::string_view k, double* out) { Fetch(k, kF64, [&](const KvValue& v) { *out = v.f; }); }
  void Get(std::string_view k, std::string* out) { Fetch(k, kStr, [&](const KvValue& v) { *out = v.s; }); }
  void Get(std::string_view k, std::vector<std::string>* out) {
    Fetch(k, kStrList, [&](const KvValue& v) { *out = v.strs; });
  }
  void Get(std::string_view k, std::vector<double>* out) { Fetch(k, kF64List, [&](const KvValue& v) { *out = v.nums; }); }
  bool Has(std::string_view k) const { return values_.count(std::string(k)) > 0; }
  const std::string& error() const { return error_; }

 private:
  template <class F>
  void Fetch(std::string_view k, uint8_t type, F&& f) {
    auto it = values_.find(std::string(k));
    if (it == values_.end()) return;
    if (it->second.type != type) {
      if (error_.empty()) error_ = "record '" + std::string(k) + "': type " + std::to_string(it->second.type) +
                                   ", expected " + std::to_string(type);
      return;
    }
    f(it->second);
  }
  std::map<std::string, KvValue> values_;
  std::string error_;
};

// ---------------------------------------------------------------- sections

// The params section: one record per VisitBuildParams field (threshold absent when
// automatic; bools as 0/1; mode and up_axis by name).
struct ParamsEncoder {
  KvWriter* kv;
  void operator()(const char* k, double v, const char*) const { kv->F64(k, v); }
  void operator()(const char* k, int v, const char*) const { kv->I64(k, v); }
  void operator()(const char* k, bool v, const char*) const { kv->I64(k, v); }
  void operator()(const char* k, const std::optional<double>& v, const char*) const {
    if (v) kv->F64(k, *v);
  }
  void operator()(const char* k, BuildMode v, const char*) const { kv->Str(k, BuildModeName(v)); }
  void operator()(const char* k, core::UpAxis v, const char*) const { kv->Str(k, core::UpAxisName(v)); }
};

struct ParamsDecoder {
  KvMap* kv;
  std::string* error;  // the first unknown name
  template <class T>
  void operator()(const char* k, T& v, const char*) const {
    kv->Get(k, &v);
  }
  void operator()(const char* k, std::optional<double>& v, const char*) const {
    if (!kv->Has(k)) return;
    double t = 0;
    kv->Get(k, &t);
    v = t;
  }
  template <class E>
  void Named(const char* k, E& v, const char* (*name)(E), std::optional<E> (*parse)(std::string_view)) const {
    std::string s = name(v);
    kv->Get(k, &s);
    if (auto e = parse(s)) v = *e;
    else if (error->empty()) *error = std::string(k) + ": unknown '" + s + "'";
  }
  void operator()(const char* k, BuildMode& v, const char*) const { Named(k, v, BuildModeName, ParseBuildMode); }
  void operator()(const char* k, core::UpAxis& v, const char*) const {
    Named<core::UpAxis>(k, v, core::UpAxisName, [](std::string_view s) { return core::ParseUpAxis(s); });
  }
};

Writer EncodeParams(const BuildParams& p) {
  KvWriter kv;
  VisitBuildParams(p, ParamsEncoder{&kv});
  return kv.Finish();
}

Result<BuildParams> DecodeParams(Reader& r) {
  auto kv = KvMap::Parse(r);
  if (!kv) return MakeError(ErrorCode::kCorrupt, r.error());
  BuildParams p;
  // Files written before the field existed blended every transition over window_s.
  p.max_blend_scale = 1;
  std::string unknown;
  VisitBuildParams(p, ParamsDecoder{&*kv, &unknown});
  if (!kv->error().empty()) return MakeError(ErrorCode::kCorrupt, kv->error());
  if (!unknown.empty()) return MakeError(ErrorCode::kCorrupt, unknown);
  if (Status s = ValidateBuildParams(p); !s.ok()) return MakeError(ErrorCode::kCorrupt, s.error().message);
  return p;
}

// The report section: one record per VisitBuildReport field (stages as two lists,
// stage_names and stage_seconds).
struct ReportEncoder {
  KvWriter* kv;
  void operator()(const char* k, int v, const char*) const { kv->I64(k, v); }
  void operator()(const char* k, long long v, const char*) const { kv->I64(k, v); }
  void operator()(const char* k, double v, const char*) const { kv->F64(k, v); }
  void operator()(const char* k, const std::string& v, const char*) const { kv->Str(k, v); }
  void operator()(const char* k, const std::vector<std::string>& v, const char*) const { kv->StrList(k, v); }
  void operator()(const char*, const std::vector<StageTime>& stages, const char*) const {
    std::vector<std::string> names;
    std::vector<double> secs;
    for (const auto& s : stages) {
      names.push_back(s.stage);
      secs.push_back(s.seconds);
    }
    kv->StrList("stage_names", names);
    kv->F64List("stage_seconds", secs);
  }
};

struct ReportDecoder {
  KvMap* kv;
  std::vector<std::string>* stage_names;
  std::vector<double>* stage_seconds;
  template <class T>
  void operator()(const char* k, T& v, const char*) const {
    kv->Get(k, &v);
  }
  void operator()(const char*, std::vector<StageTime>&, const char*) const {
    kv->Get("stage_names", stage_names);
    kv->Get("stage_seconds", stage_seconds);
  }
};

Writer EncodeReport(const BuildReport& r) {
  KvWriter kv;
  VisitBuildReport(r, ReportEncoder{&kv});
  return kv.Finish();
}

Result<BuildReport> DecodeReport(Reader& rd) {
  auto kv = KvMap::Parse(rd);
  if (!kv) return MakeError(ErrorCode::kCorrupt, rd.error());
  BuildReport r;
  std::vector<std::string> names;
  std::vector<double> secs;
  VisitBuildReport(r, ReportDecoder{&*kv, &names, &secs});
  if (!kv->error().empty()) return MakeError(ErrorCode::kCorrupt, kv->error());
  if (names.size() != secs.size())
    return MakeError(ErrorCode::kCorrupt, "stage_names: " + std::to_string(names.size()) +
                                              " names, expected one per stage time (" + std::to_string(secs.size()) + ")");
  for (size_t s = 0; s < names.size(); ++s) r.stages.push_back({names[s], secs[s]});
  return r;
}

Writer EncodeSkeleton(const core::Skeleton& sk) {
  Writer w;
  w.U32(static_cast<uint32_t>(sk.num_joints()));
  for (const core::Joint& j : sk.joints()) {
    w.Str(j.name);
    w.I32(j.parent);
    for (int a = 0; a < 3; ++a) w.F64(j.offset[a]);
    w.U8(static_cast<uint8_t>(j.channels.size()));
    for (core::Channel c : j.channels) w.U8(static_cast<uint8_t>(c));
    w.U8(j.end_site ? 1 : 0);
    if (j.end_site)
      for (int a = 0; a < 3; ++a) w.F64((*j.end_site)[a]);
  }
  return w;
}

Result<core::SkeletonPtr> DecodeSkeleton(Reader& r) {
  // name length (4) + parent (4) + offset (24) + channel count (1) + end flag (1)
  const size_t n = r.Count("joints", 34);
  if (r.ok() && n == 0) return MakeError(ErrorCode::kCorrupt, "no joints");
  std::vector<core::Joint> joints;
  joints.reserve(n);
  for (size_t q = 0; q < n && r.ok(); ++q) {
    core::Joint j;
    j.name = r.Str(4096);
    j.parent = r.I32();
    for (int a = 0; a < 3; ++a) j.offset[a] = r.F64();
    if (r.ok() && !(j.offset.cwiseAbs().maxCoeff() <= kMaxCoordinate))
      r.Fail("joint " + std::to_string(q) + ": offset not finite or beyond 1e12 file units");
    const uint8_t nc = r.U8();
    if (nc > 6) r.Fail("joint " + std::to_string(q) + ": " + std::to_string(nc) + " channels, expected at most 6");
    for (int c = 0; c < nc && r.ok(); ++c) {
      const uint8_t code = r.U8();
      if (code > static_cast<uint8_t>(core::Channel::kZrotation))
        r.Fail("joint " + std::to_string(q) + ": unknown channel code " + std::to_string(code));
      j.channels.push_back(static_cast<core::Channel>(code));
    }
    const uint8_t has_end = r.U8();
    if (has_end > 1) r.Fail("joint " + std::to_string(q) + ": bad End Site flag " + std::to_string(has_end));
    if (has_end == 1) {
      Eigen::Vector3d e;
      for (int a = 0; a < 3; ++a) e[a] = r.F64();
      if (r.ok() && !(e.cwiseAbs().maxCoeff() <= kMaxCoordinate))
        r.Fail("joint " + std::to_string(q) + ": End Site not finite or beyond 1e12 file units");
      j.end_site = e;
    }
    joints.push_back(std::move(j));
  }
  if (!r.ok()) return MakeError(ErrorCode::kCorrupt, r.error());
  auto sk = core::Skeleton::Create(std::move(joints));
  if (!sk.ok()) return MakeError(ErrorCode::kCorrupt, sk.error().message);
  return core::SkeletonPtr(std::make_shared<const core::Skeleton>(std::move(sk).value()));
}

// "LAYO": the skeleton's BodyFacts (read from the frames) and the source layout the
// output is written in (core/source_layout.h). Absent in files written before it: the
// skeleton then has no facts and the layout is the identity.
Writer EncodeLayout(const core::Skeleton& sk, const core::SourceLayout& layout) {
  Writer w;
  const core::BodyFacts* b = sk.body();
  w.U8(b ? 1 : 0);
  if (b) {
    w.F64(b->body_length);
    w.F64(b->units_per_metre);
    w.Str(b->up_axis);
    w.I32(b->travel_joint);
    for (int a = 0; a < 3; ++a) w.F64(b->forward_local[a]);
    w.U8(b->feet ? 1 : 0);
    if (b->feet)
      for (const core::Foot& f : b->feet->feet) {
        w.I32(f.leg_root);
        w.U32(static_cast<uint32_t>(f.joints.size()));
        for (int j : f.joints) w.I32(j);
        w.U8(f.toe_end_site ? 1 : 0);
      }
  }
  const bool has = layout.source && !layout.identity;
  w.U8(has ? 1 : 0);
  if (has) {
    const Writer src = EncodeSkeleton(*layout.source);
    w.Bytes(src.str());
    w.F64(layout.to_y_up.w());
    w.F64(layout.to_y_up.x());
    w.F64(layout.to_y_up.y());
    w.F64(layout.to_y_up.z());
    w.I32(layout.up_axis);
    w.U32(static_cast<uint32_t>(layout.source_of.size()));
    for (int j : layout.source_of) w.I32(j);
    for (int j = 0; j < layout.source->num_joints(); ++j) {
      const Eigen::Quaterniond& q = layout.fixed_rotation[j];
      w.F64(q.w());
      w.F64(q.x());
      w.F64(q.y());
      w.F64(q.z());
      for (int a = 0; a < 3; ++a) w.F64(layout.fixed_translation[j][a]);
    }
  }
  return w;
}

// "SRCF": u32 clip count, then per clip (the CLIP section's order) i32 ClipSource::
// source_frames, the piece's length in its source file's frames. Absent in files written
// before it: 0 (source_frames.h then estimates a piece's last source frame).
Writer EncodeSourceFrames(const MotionDatabase& db) {
  Writer w;
  w.U32(static_cast<uint32_t>(db.sources.size()));
  for (const ClipSource& s : db.sources) w.I32(s.source_frames);
  return w;
}

Status DecodeSourceFrames(Reader& r, MotionDatabase* db) {
  const size_t n = r.Count("clips", 4);
  if (r.ok() && n != db->sources.size())
    return MakeError(ErrorCode::kCorrupt, std::to_string(n) + " clips, the CLIP section has " +
                                              std::to_string(db->sources.size()));
  for (size_t c = 0; c < n && r.ok(); ++c) {
    const int v = r.I32();
    if (r.ok() && (v < 0 || v > (1 << 30)))
      return MakeError(ErrorCode::kCorrupt, "clip '" + db->sources[c].name + "': " + std::to_string(v) +
                                                " source frames, expected 0..2^30");
    db->sources[c].source_frames = v;
  }
  if (!r.ok()) return MakeError(ErrorCode::kCorrupt, r.error());
  return Status::Ok();
}

// Decodes "LAYO" for the canonical skeleton `sk`: returns it carrying the facts, and
// fills *layout (identity when the section has none). Every index is checked against
// the skeletons, every number for finiteness.
Result<core::SkeletonPtr> DecodeLayout(Reader& r, const core::SkeletonPtr& sk, core::SourceLayout* layout) {
  const int n = sk->num_joints();
  auto joint_ok = [&](int j, int count) { return j >= 0 && j < count; };
  core::SkeletonPtr out = sk;
  if (r.U8() == 1) {
    core::BodyFacts b;
    b.body_length = r.F64();
    b.units_per_metre = r.F64();
    b.up_axis = r.Str(16);
    b.travel_joint = r.I32();
    for (int a = 0; a < 3; ++a) b.forward_local[a] = r.F64();
    if (r.ok() && !(b.body_length > 0 && b.body_length <= kMaxCoordinate && std::isfinite(b.units_per_metre) &&
                    b.forward_local.allFinite() && joint_ok(b.travel_joint, n)))
      r.Fail("body facts: body length, units per metre, forward axis or travel joint out of range");
    if (r.U8() == 1) {
      core::FootJoints feet;
      for (core::Foot& f : feet.feet) {
        f.leg_root = r.I32();
        const size_t count = r.Count("foot joints", 4);
        if (r.ok() && (count == 0 || count > static_cast<size_t>(n))) r.Fail("foot: " + std::to_string(count) + " joints");
        for (size_t i = 0; i < count && r.ok(); ++i) {
          f.joints.push_back(r.I32());
          if (!joint_ok(f.joints.back(), n)) r.Fail("foot joint " + std::to_string(f.joints.back()) + " out of range");
        }
        f.toe_end_site = r.U8() == 1;
        if (r.ok() && !joint_ok(f.leg_root, n)) r.Fail("leg root out of range");
      }
      b.feet = feet;
    }
    if (!r.ok()) return MakeError(ErrorCode::kCorrupt, r.error());
    out = std::make_shared<const core::Skeleton>(sk->WithBody(std::move(b)));
  }
  if (r.U8() != 1) {
    if (!r.ok()) return MakeError(ErrorCode::kCorrupt, r.error());
    *layout = core::IdentityLayout(out);
    return out;
  }
  auto src = DecodeSkeleton(r);
  if (!src.ok()) return MakeError(ErrorCode::kCorrupt, "source skeleton: " + src.error().message);
  core::SourceLayout l;
  l.source = src.value();
  const int ns = l.source->num_joints();
  double q[4];
  for (double& v : q) v = r.F64();
  l.to_y_up = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  l.up_axis = r.I32();
  if (r.ok() && !(std::isfinite(l.to_y_up.norm()) && std::abs(l.to_y_up.norm() - 1) < 1e-6 && joint_ok(l.up_axis, 3)))
    r.Fail("up rotation is not a unit quaternion, or up axis out of range");
  const size_t count = r.Count("canonical joints", 4);
  if (r.ok() && count != static_cast<size_t>(n))
    r.Fail(std::to_string(count) + " canonical joints, expected " + std::to_string(n));
  l.canonical_of.assign(ns, -1);
  for (size_t c = 0; c < count && r.ok(); ++c) {
    const int j = r.I32();
    if (!joint_ok(j, ns) || l.canonical_of[j] >= 0) {
      r.Fail("canonical joint " + std::to_string(c) + ": source joint " + std::to_string(j) + " out of range or repeated");
      break;
    }
    l.source_of.push_back(j);
    l.canonical_of[j] = static_cast<int>(c);
  }
  for (int j = 0; j < ns && r.ok(); ++j) {
    double v[7];
    for (double& x : v) x = r.F64();
    l.fixed_rotation.push_back(Eigen::Quaterniond(v[0], v[1], v[2], v[3]).normalized());
    l.fixed_translation.emplace_back(v[4], v[5], v[6]);
    if (r.ok() && !(l.fixed_rotation.back().coeffs().allFinite() &&
                    l.fixed_translation.back().cwiseAbs().maxCoeff() <= kMaxCoordinate))
      r.Fail("source joint " + std::to_string(j) + ": fixed values not finite or beyond 1e12 file units");
  }
  if (!r.ok()) return MakeError(ErrorCode::kCorrupt, r.error());
  *layout = std::move(l);
  return out;
}

// Appends to w (the largest section: written in place).
void EncodeClips(const MotionDatabase& db, Writer& w) {
  size_t bytes = 12;
  for (size_t c = 0; c < db.clips.size(); ++c)
    bytes += 32 + db.sources[c].name.size() + db.sources[c].path.size() +
             static_cast<size_t>(db.clips[c].num_frames()) * (32 * db.clips[c].num_joints() + 24 * db.clips[c].num_slots());
  w.Reserve(bytes);
  w.F64(db.frame_time);
  w.U32(static_cast<uint32_t>(db.clips.size()));
  for (size_t c = 0; c < db.clips.size(); ++c) {
    const core::Motion& m = db.clips[c];
    const ClipSource& s = db.sources[c];
    w.Str(s.name);
    w.Str(s.path);
    w.U64(s.source_checksum);
    w.I32(s.source_first_frame);
    w.F64(s.source_fps);
    w.U32(static_cast<uint32_t>(m.num_frames()));
    const size_t nr = static_cast<size_t>(m.num_frames()) * m.num_joints();
    const Eigen::Quaterniond* q = m.rotations_data();
    for (size_t k = 0; k < nr; ++k) {
      w.F64(q[k].w());
      w.F64(q[k].x());
      w.F64(q[k].y());
      w.F64(q[k].z());
    }
    const size_t nt = static_cast<size_t>(m.num_frames()) * m.num_slots();
    const Eigen::Vector3d* t = m.translations_data();
    for (size_t k = 0; k < nt; ++k)
      for (int a = 0; a < 3; ++a) w.F64(t[k][a]);
  }
}

Status DecodeClips(Reader& r, const core::SkeletonPtr& sk, MotionDatabase* db) {
  db->skeleton = sk;
  db->frame_time = r.F64();
  if (r.ok() && !(db->frame_time > 0 && db->frame_time <= 10))
    return MakeError(ErrorCode::kCorrupt, "frame time " + std::to_string(db->frame_time) + " s, expected (0, 10]");
  // name (4) + path (4) + checksum (8) + first frame (4) + fps (8) + frames (4)
  const size_t nc = r.Count("clips", 32);
  const size_t J = static_cast<size_t>(sk->num_joints());
  const size_t S = sk->translated_joints().size();
  const size_t frame_bytes = J * 32 + S * 24;
  for (size_t c = 0; c < nc && r.ok(); ++c) {
    ClipSource s;
    s.name = r.Str(4096);
    s.path = r.Str(1 << 16);
    s.source_checksum = r.U64();
    s.source_first_frame = r.I32();
    s.source_fps = r.F64();
    const uint32_t nf = r.U32();
    if (!r.ok()) break;
    if (nf > r.remaining() / frame_bytes) {
      r.Fail("clip '" + s.name + "': " + std::to_string(nf) + " frames need " +
             std::to_string(static_cast<unsigned long long>(nf) * frame_bytes) + " bytes, " +
             std::to_string(r.remaining()) + " left");
      break;
    }
    core::Motion m(sk, db->frame_time, static_cast<int>(nf));
    m.set_name(s.name);
    // All rotations (frames x joints), then all translations (frames x slots).
    for (uint32_t f = 0; f < nf && r.ok(); ++f)
      for (size_t j = 0; j < J; ++j) {
        const double qw = r.F64(), qx = r.F64(), qy = r.F64(), qz = r.F64();
        const double n2 = qw * qw + qx * qx + qy * qy + qz * qz;
        if (!(std::abs(n2 - 1) < 1e-6)) {
          r.Fail("clip '" + s.name + "': frame " + std::to_string(f) + " joint " + std::to_string(j) +
                 ": not a unit quaternion");
          break;
        }
        m.rotation(static_cast<int>(f), static_cast<int>(j)) = Eigen::Quaterniond(qw, qx, qy, qz);
      }
    for (uint32_t f = 0; f < nf && r.ok(); ++f)
      for (size_t t = 0; t < S; ++t) {
        Eigen::Vector3d v;
        for (int a = 0; a < 3; ++a) v[a] = r.F64();
        if (!(v.cwiseAbs().maxCoeff() <= kMaxCoordinate)) {
          r.Fail("clip '" + s.name + "': frame " + std::to_string(f) + ": translation not finite or beyond 1e12 file units");
          break;
        }
        m.translation(static_cast<int>(f), static_cast<int>(t)) = v;
      }
    if (!r.ok()) break;
    db->clips.push_back(std::move(m));
    db->sources.push_back(std::move(s));
  }
  if (!r.ok()) return MakeError(ErrorCode::kCorrupt, r.error());
  return Status::Ok();
}

Writer EncodeTransitions(const MotionGraph& g) {
  Writer w;
  w.I32(g.window_frames());
  w.U32(static_cast<uint32_t>(g.transitions().size()));
  for (const Transition& t : g.transitions()) {
    w.I32(t.from_clip);
    w.I32(t.from_frame);
    w.I32(t.to_clip);
    w.I32(t.to_frame);
    w.F32(t.cost);
    w.F64(t.align.theta);
    w.F64(t.align.tx);
    w.F64(t.align.tz);
  }
  return w;
}

// Transitions are checked against the clips here, before MotionGraph::Build sees them:
// frame indices near INT_MAX / INT_MIN overflowed its window arithmetic (UBSan); costs
// must be finite and >= 0 for the searches' bounds; Build stores window_frames floor
// samples per transition, so transitions x window is bounded by the file size
// (kMaxSamplesPerByte) to keep memory proportional to the input. (Findings of the graph
// file fuzzing work; regression tests in tests/graph/graph_file_test.cc.)
Status DecodeTransitions(Reader& r, const MotionDatabase& db, size_t payload_bytes, int* window_frames,
                         std::vector<Transition>* out) {
  *window_frames = r.I32();
  if (r.ok() && !(*window_frames >= 1 && *window_frames <= 1000000))
    return MakeError(ErrorCode::kCorrupt,
                     "window frames " + std::to_string(*window_frames) + ", expected 1..1000000");
  const size_t n = r.Count("transitions", 44);
  if (r.ok() && n * static_cast<size_t>(*window_frames) > kMaxSamplesPerByte * payload_bytes)
    return MakeError(ErrorCode::kCorrupt, std::to_string(n) + " transitions of " + std::to_string(*window_frames) +
                                              "-frame windows need " +
                                              std::to_string(n * static_cast<size_t>(*window_frames)) +
                                              " samples, more than " + std::to_string(kMaxSamplesPerByte) +
                                              " per byte of a " + std::to_string(payload_bytes) + "-byte payload");
  out->reserve(n);
  for (size_t q = 0; q < n && r.ok(); ++q) {
    Transition t;
    t.from_clip = r.I32();
    t.from_frame = r.I32();
    t.to_clip = r.I32();
    t.to_frame = r.I32();
    t.cost = r.F32();
    t.align.theta = r.F64();
    t.align.tx = r.F64();
    t.align.tz = r.F64();
    if (!r.ok()) break;
    const std::string which = "transition " + std::to_string(q) + ": ";
    if (t.from_clip < 0 || t.from_clip >= db.num_clips() || t.to_clip < 0 || t.to_clip >= db.num_clips())
      return MakeError(ErrorCode::kCorrupt, which + "clip " + std::to_string(t.from_clip) + " -> " +
                                                std::to_string(t.to_clip) + ", expected 0.." +
                                                std::to_string(db.num_clips() - 1));
    const int from_frames = db.clips[t.from_clip].num_frames(), to_frames = db.clips[t.to_clip].num_frames();
    if (t.from_frame < 0 || t.from_frame >= from_frames || t.to_frame < 0 || t.to_frame >= to_frames)
      return MakeError(ErrorCode::kCorrupt, which + "frame " + std::to_string(t.from_frame) + " -> " +
                                                std::to_string(t.to_frame) + ", expected 0.." +
                                                std::to_string(from_frames - 1) + " -> 0.." +
                                                std::to_string(to_frames - 1));
    if (!(std::isfinite(t.cost) && t.cost >= 0))
      return MakeError(ErrorCode::kCorrupt, which + "cost " + std::to_string(t.cost) + ", expected finite and >= 0");
    if (!(std::abs(t.align.theta) <= kMaxAngle && std::abs(t.align.tx) <= kMaxCoordinate &&
          std::abs(t.align.tz) <= kMaxCoordinate))
      return MakeError(ErrorCode::kCorrupt, which + "alignment out of range (theta " + std::to_string(t.align.theta) +
                                                ", x " + std::to_string(t.align.tx) + ", z " +
                                                std::to_string(t.align.tz) + ")");
    out->push_back(t);
  }
  if (!r.ok()) return MakeError(ErrorCode::kCorrupt, r.error());
  return Status::Ok();
}

// "BLEN": u32 count (= transitions), i32 blend window per transition, in the
// transitions section's order. Written only when some window differs from the graph's
// window_frames, so graphs with Kovar's fixed blend keep their bytes; files without it
// (and files of older versions) blend every transition over window_frames.
bool HasLongerBlends(const MotionGraph& g) {
  for (const Transition& t : g.transitions())
    if (t.window != g.window_frames()) return true;
  return false;
}

Writer EncodeBlendWindows(const MotionGraph& g) {
  Writer w;
  w.U32(static_cast<uint32_t>(g.transitions().size()));
  for (const Transition& t : g.transitions()) w.I32(t.window);
  return w;
}

// Windows of 1..1000000 frames, one per transition; their sum bounded like the
// transitions section's samples (kMaxSamplesPerByte), since MotionGraph::Build stores
// one floor sample per blended frame. Room in the clips: MotionGraph::Build checks it.
Status DecodeBlendWindows(Reader& r, size_t payload_bytes, std::vector<Transition>* transitions) {
  const uint32_t n = r.U32();
  if (r.ok() && n != transitions->size())
    return MakeError(ErrorCode::kCorrupt, std::to_string(n) + " windows for " + std::to_string(transitions->size()) +
                                              " transitions");
  size_t total = 0;
  for (size_t q = 0; q < transitions->size() && r.ok(); ++q) {
    const int32_t w = r.I32();
    if (!r.ok()) break;
    if (!(w >= 1 && w <= 1000000))
      return MakeError(ErrorCode::kCorrupt,
                       "transition " + std::to_string(q) + ": window " + std::to_string(w) + ", expected 1..1000000");
    total += static_cast<size_t>(w);
    if (total > kMaxSamplesPerByte * payload_bytes)
      return MakeError(ErrorCode::kCorrupt, "blend windows need more than " + std::to_string(kMaxSamplesPerByte) +
                                                " samples per byte of a " + std::to_string(payload_bytes) +
                                                "-byte payload (at transition " + std::to_string(q) + ")");
    (*transitions)[q].window = w;
  }
  if (!r.ok()) return MakeError(ErrorCode::kCorrupt, r.error());
  return Status::Ok();
}

// "FEAT": u32 section version, f64 frame time, i32 future frames x3, i32 feet x2,
// u32 frames, u32 dims, f32 mean x dims, u32 groups, f32 scale x groups, f64
// default weight x groups, u8 candidate x frames, f32 raw x frames x dims.
// Appends to w (written in place).
void EncodeFeatures(const FeatureDatabase& fd, Writer& w) {
  w.Reserve(64 + fd.mean.size() * 4 + fd.candidate.size() + fd.raw.size() * 4);
  w.U32(kFeaturesVersion);
  w.F64(fd.frame_time);
  for (int f : fd.future_frames) w.I32(f);
  for (int j : fd.feet) w.I32(j);
  w.U32(static_cast<uint32_t>(fd.num_frames));
  w.U32(kFeatureDims);
  for (float m : fd.mean) w.F32(m);
  w.U32(kNumFeatureGroups);
  for (float s : fd.scale) w.F32(s);
  for (double d : fd.default_weights.w) w.F64(d);
  for (uint8_t c : fd.candidate) w.U8(c);
  for (float v : fd.raw) w.F32(v);
}

// Null tables (the serving bundle builds them instead) for a section version
// this reader does not know; an error for a malformed one.
Result<std::unique_ptr<MatchingTables>> DecodeFeatures(Reader& r, const MotionDatabase& db) {
  const uint32_t version = r.U32();
  if (r.ok() && version != kFeaturesVersion) {
    r.View(r.remaining());
    return std::unique_ptr<MatchingTables>();
  }
  FeatureDatabase fd;
  fd.frame_time = r.F64();
  for (int& f : fd.future_frames) f = r.I32();
  for (int& j : fd.feet) j = r.I32();
  const uint32_t frames = r.U32(), dims = r.U32();
  if (!r.ok()) return MakeError(ErrorCode::kCorrupt, r.error());
  if (frames != static_cast<uint32_t>(db.num_frames()) || dims != kFeatureDims)
    return MakeError(ErrorCode::kCorrupt, std::to_string(frames) + " frames of " + std::to_string(dims) +
                                              " features, expected " + std::to_string(db.num_frames()) + " of " +
                                              std::to_string(kFeatureDims));
  fd.num_frames = static_cast<int>(frames);
  for (float& m : fd.mean) m = r.F32();
  if (r.U32() != kNumFeatureGroups && r.ok()) return MakeError(ErrorCode::kCorrupt, "feature group count mismatch");
  for (float& s : fd.scale) s = r.F32();
  for (double& d : fd.default_weights.w) d = r.F64();
  const size_t need = static_cast<size_t>(frames) * (1 + 4 * kFeatureDims);
  if (r.ok() && r.remaining() != need)
    return MakeError(ErrorCode::kCorrupt, std::to_string(r.remaining()) + " bytes of rows, expected " + std::to_string(need));
  fd.candidate.resize(frames);
  for (uint8_t& c : fd.candidate) c = r.U8();
  fd.raw.resize(static_cast<size_t>(frames) * kFeatureDims);
  for (float& v : fd.raw) v = r.F32();
  if (!r.ok()) return MakeError(ErrorCode::kCorrupt, r.error());
  MG_RETURN_IF_ERROR(CheckFeatureDatabase(fd, db));
  auto t = std::make_unique<MatchingTables>();
  t->features = std::move(fd);
  t->index = FeatureIndex(t->features);
  return t;
}

uint32_t ReadU32(std::string_view b, size_t at) {
  uint32_t v = 0;
  for (int k = 0; k < 4; ++k) v |= uint32_t(uint8_t(b[at + k])) << (8 * k);
  return v;
}
uint64_t ReadU64(std::string_view b, size_t at) {
  uint64_t v = 0;
  for (int k = 0; k < 8; ++k) v |= uint64_t(uint8_t(b[at + k])) << (8 * k);
  return v;
}

}  // namespace

uint64_t Fnv1a64(std::string_view bytes, uint64_t seed) {
  uint64_t h = seed;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

std::string SerializeBuildParams(const BuildParams& params) { return EncodeParams(params).str(); }

Result<BuildParams> ParseBuildParams(std::string_view bytes) {
  Reader r(bytes);
  auto p = DecodeParams(r);
  if (!p.ok()) return p;
  if (!r.ok()) return MakeError(ErrorCode::kCorrupt, "params: " + r.error());
  if (r.remaining() != 0)
    return MakeError(ErrorCode::kCorrupt, "params: " + std::to_string(r.remaining()) + " unexpected bytes at the end");
  return p;
}

bool LooksLikeGraphFile(std::string_view first_bytes) {
  return first_bytes.size() >= sizeof(kMagic) && std::memcmp(first_bytes.data(), kMagic, sizeof(kMagic)) == 0;
}

namespace {

// The sections up to the clips (the header's place first, zeros): ~87 % of the cmu/
// file. The large one is encoded in place: fresh pages are costly here (page faults),
// so its 19 MB are written once, not copied from section to payload to file image.
void AppendHeadSections(const MotionGraph& graph, const BuildParams& params, Writer& out) {
  out.Bytes(std::string(kGraphFileHeaderSize, '\0'));
  out.Section(kTagParams, EncodeParams(params));
  out.Section(kTagSkeleton, EncodeSkeleton(*graph.database().skeleton));
  out.SectionInPlace(kTagClips, [&](Writer& w) { EncodeClips(graph.database(), w); });
}

// The sections after the clips.
void AppendTailSections(const MotionGraph& graph, const BuildReport& report, const FeatureDatabase* features,
                        Writer& out) {
  std::optional<FeatureDatabase> built;  // the features when not given (none when the database cannot be matched)
  if (!features) {
    auto fd = BuildFeatureDatabase(graph.database());
    if (fd.ok()) features = &built.emplace(std::move(fd).value());
  }
  out.Section(kTagTransitions, EncodeTransitions(graph));
  if (HasLongerBlends(graph)) out.Section(kTagBlendWindows, EncodeBlendWindows(graph));
  out.Section(kTagStats, EncodeReport(report));
  if (features) out.SectionInPlace(kTagFeatures, [&](Writer& w) { EncodeFeatures(*features, w); });
  out.Section(kTagLayout, EncodeLayout(*graph.database().skeleton, graph.database().layout));
  out.Section(kTagSourceFrames, EncodeSourceFrames(graph.database()));
}

// The header: magic, version, header size, the payload's size and checksum (the
// payload: everything after the header), the header's own checksum.
std::string GraphFileHeader(size_t payload_size, uint64_t payload_checksum) {
  Writer header;
  header.Bytes(std::string_view(kMagic, sizeof(kMagic)));
  header.U32(kGraphFileVersion);
  header.U32(static_cast<uint32_t>(kGraphFileHeaderSize));
  header.U64(payload_size);
  header.U64(payload_checksum);
  header.U64(Fnv1a64(header.str()));
  return std::move(header.str());
}

}  // namespace

std::string SerializeGraph(const MotionGraph& graph, const BuildParams& params, const BuildReport& report,
                           const FeatureDatabase* features) {
  // One buffer: the header's place, the sections, then the header filled in.
  Writer out;
  AppendHeadSections(graph, params, out);
  AppendTailSections(graph, report, features, out);
  const std::string_view payload = std::string_view(out.str()).substr(kGraphFileHeaderSize);
  out.str().replace(0, kGraphFileHeaderSize, GraphFileHeader(payload.size(), Fnv1a64(payload)));
  return std::move(out.str());
}

namespace {

// The payload, after the header's checks in order: magic, version, header size, header
// checksum, payload size against the file size, payload checksum.
Result<std::string_view> CheckedPayload(std::string_view bytes, const std::string& prefix) {
  auto corrupt = [&](const std::string& m) { return MakeError(ErrorCode::kCorrupt, prefix + m); };
  if (bytes.empty()) return corrupt("empty file");
  if (std::memcmp(bytes.data(), kMagic, std::min(bytes.size(), sizeof(kMagic))) != 0)
    return corrupt("not a mograph graph file (bad magic)");
  if (bytes.size() < kGraphFileHeaderSize)
    return corrupt("truncated: expected at least " + std::to_string(kGraphFileHeaderSize) + " bytes, got " +
                   std::to_string(bytes.size()));
  const uint32_t version = ReadU32(bytes, 8);
  if (version != kGraphFileVersion)
    return corrupt("version " + std::to_string(version) + ", expected " + std::to_string(kGraphFileVersion));
  const uint32_t header_size = ReadU32(bytes, 12);
  if (header_size != kGraphFileHeaderSize)
    return corrupt("header size " + std::to_string(header_size) + ", expected " + std::to_string(kGraphFileHeaderSize));
  if (Fnv1a64(bytes.substr(0, 32)) != ReadU64(bytes, 32)) return corrupt("checksum mismatch (header)");
  const uint64_t payload_size = ReadU64(bytes, 16);
  const uint64_t have = bytes.size() - header_size;
  if (payload_size != have) {
    const unsigned long long expected = static_cast<unsigned long long>(header_size) + payload_size;
    if (payload_size > have)
      return corrupt("truncated: expected " + std::to_string(expected) + " bytes, got " + std::to_string(bytes.size()));
    return corrupt("expected " + std::to_string(expected) + " bytes, got " + std::to_string(bytes.size()) +
                   " (trailing data)");
  }
  const std::string_view payload = bytes.substr(header_size);
  if (Fnv1a64(payload) != ReadU64(bytes, 24)) return corrupt("checksum mismatch");
  return payload;
}

// The payload's sections by tag: each at most once, within the payload, the required
// ones present.
Result<std::map<uint32_t, std::string_view>> SectionTable(std::string_view payload, const std::string& prefix) {
  auto corrupt = [&](const std::string& m) { return MakeError(ErrorCode::kCorrupt, prefix + m); };
  std::map<uint32_t, std::string_view> sections;
  Reader top(payload);
  while (top.ok() && top.remaining() > 0) {
    const uint32_t tag = top.U32();
    const uint64_t size = top.U64();
    if (!top.ok()) break;
    if (size > top.remaining())
      return corrupt("section " + TagName(tag) + ": size " + std::to_string(size) + ", only " +
                     std::to_string(top.remaining()) + " bytes left");
    if (!sections.emplace(tag, top.View(static_cast<size_t>(size))).second)
      return corrupt("section " + TagName(tag) + " appears twice");
  }
  if (!top.ok()) return corrupt("sections: " + top.error());
  for (uint32_t tag : {kTagParams, kTagSkeleton, kTagClips, kTagTransitions, kTagStats})
    if (!sections.count(tag)) return corrupt("section " + TagName(tag) + " missing");
  return sections;
}

}  // namespace

Result<LoadedGraph> ParseGraph(std::string_view bytes, std::string_view source_name) {
  const std::string prefix = source_name.empty() ? "graph file: " : "graph file: " + std::string(source_name) + ": ";
  auto corrupt = [&](const std::string& m) { return MakeError(ErrorCode::kCorrupt, prefix + m); };
  auto checked = CheckedPayload(bytes, prefix);
  if (!checked.ok()) return checked.error();
  const std::string_view payload = checked.value();
  auto table = SectionTable(payload, prefix);
  if (!table.ok()) return table.error();
  std::map<uint32_t, std::string_view>& sections = table.value();

  auto section_error = [&](uint32_t tag, const std::string& m) { return corrupt("section " + TagName(tag) + ": " + m); };
  auto finish = [&](uint32_t tag, Reader& r) -> Status {
    if (!r.ok()) return section_error(tag, r.error());
    if (r.remaining() != 0)
      return section_error(tag, std::to_string(r.remaining()) + " unexpected bytes at the end");
    return Status::Ok();
  };

  LoadedGraph out;
  {
    Reader r(sections[kTagParams]);
    auto p = DecodeParams(r);
    if (!p.ok()) return section_error(kTagParams, p.error().message);
    MG_RETURN_IF_ERROR(finish(kTagParams, r));
    out.params = std::move(p).value();
  }
  {
    Reader r(sections[kTagStats]);
    auto rep = DecodeReport(r);
    if (!rep.ok()) return section_error(kTagStats, rep.error().message);
    MG_RETURN_IF_ERROR(finish(kTagStats, r));
    out.report = std::move(rep).value();
  }
  core::SkeletonPtr skeleton;
  {
    Reader r(sections[kTagSkeleton]);
    auto sk = DecodeSkeleton(r);
    if (!sk.ok()) return section_error(kTagSkeleton, sk.error().message);
    MG_RETURN_IF_ERROR(finish(kTagSkeleton, r));
    skeleton = std::move(sk).value();
  }
  core::SourceLayout layout;
  if (auto it = sections.find(kTagLayout); it != sections.end()) {
    Reader r(it->second);
    auto with = DecodeLayout(r, skeleton, &layout);
    if (!with.ok()) return section_error(kTagLayout, with.error().message);
    MG_RETURN_IF_ERROR(finish(kTagLayout, r));
    skeleton = std::move(with).value();
  } else {
    layout = core::IdentityLayout(skeleton);
  }
  auto db = std::make_shared<MotionDatabase>();
  db->layout = std::move(layout);
  {
    Reader r(sections[kTagClips]);
    if (Status s = DecodeClips(r, skeleton, db.get()); !s.ok()) return section_error(kTagClips, s.error().message);
    MG_RETURN_IF_ERROR(finish(kTagClips, r));
  }
  if (auto it = sections.find(kTagSourceFrames); it != sections.end()) {
    Reader r(it->second);
    if (Status s = DecodeSourceFrames(r, db.get()); !s.ok()) return section_error(kTagSourceFrames, s.error().message);
    MG_RETURN_IF_ERROR(finish(kTagSourceFrames, r));
  }
  int window_frames = 0;
  std::vector<Transition> transitions;
  {
    Reader r(sections[kTagTransitions]);
    if (Status s = DecodeTransitions(r, *db, payload.size(), &window_frames, &transitions); !s.ok())
      return section_error(kTagTransitions, s.error().message);
    MG_RETURN_IF_ERROR(finish(kTagTransitions, r));
  }
  if (auto it = sections.find(kTagBlendWindows); it != sections.end()) {
    Reader r(it->second);
    if (Status s = DecodeBlendWindows(r, payload.size(), &transitions); !s.ok())
      return section_error(kTagBlendWindows, s.error().message);
    MG_RETURN_IF_ERROR(finish(kTagBlendWindows, r));
  }
  if (Status s = db->Finalize(); !s.ok()) return corrupt(s.error().message);
  GraphAssemblyOptions options;
  options.window_frames = window_frames;
  auto graph = MotionGraph::Build(std::move(db), std::move(transitions), options);
  if (!graph.ok()) return corrupt(graph.error().message);
  out.graph = std::move(graph).value();
  if (sections.count(kTagFeatures)) {  // absent in older files: the serving bundle builds them
    Reader r(sections[kTagFeatures]);
    auto ft = DecodeFeatures(r, out.graph->database());
    if (!ft.ok()) return section_error(kTagFeatures, ft.error().message);
    MG_RETURN_IF_ERROR(finish(kTagFeatures, r));
    out.matching = std::move(ft).value();
  }
  return out;
}

Status SaveGraph(const MotionGraph& graph, const BuildParams& params, const BuildReport& report,
                 const std::filesystem::path& path, const FeatureDatabase* features) {
  // SerializeGraph's bytes, but the payload's checksum (FNV-1a: one serial chain, ~1.5 ns
  // a byte) runs on a thread of its own: over the head sections while the tail ones are
  // encoded and both are written, then over the tail; the header is written last.
  auto file = core::AtomicFile::Create(path);
  if (!file.ok()) return file.error();
  Writer head;
  AppendHeadSections(graph, params, head);
  const std::string_view head_payload = std::string_view(head.str()).substr(kGraphFileHeaderSize);
  uint64_t head_checksum = 0;
  std::thread checksum([&] { head_checksum = Fnv1a64(head_payload); });
  Writer tail;
  AppendTailSections(graph, report, features, tail);
  Status written = file->WriteAt(kGraphFileHeaderSize, head_payload);
  if (written.ok()) written = file->WriteAt(head.size(), tail.str());
  file->StartWriteback();
  checksum.join();
  MG_RETURN_IF_ERROR(written);
  const uint64_t payload_checksum = Fnv1a64(tail.str(), head_checksum);
  MG_RETURN_IF_ERROR(file->WriteAt(0, GraphFileHeader(head_payload.size() + tail.size(), payload_checksum)));
  return file->Commit();
}

Result<LoadedGraph> LoadGraph(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    return MakeError(ErrorCode::kNotFound, "graph file: " + path.string() + ": no such file");
  auto bytes = core::ReadFileToString(path, size_t{1} << 34);
  if (!bytes.ok()) return bytes.error();
  return ParseGraph(bytes.value(), path.filename().string());
}

}  // namespace mg::graph
