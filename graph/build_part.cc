#include "graph/build_part.h"

#include <bit>
#include <cmath>

#include "core/file_io.h"
#include "graph/graph_file.h"

namespace mg::graph {
namespace {

constexpr char kMagic[8] = {'M', 'G', 'P', 'A', 'R', 'T', '\0', '\0'};
constexpr size_t kHeaderSize = 40;
constexpr size_t kMaxString = size_t{1} << 20;
constexpr size_t kMinimumBytes = 12;
constexpr size_t kMinInputBytes = 4 + 4 + 8 + 8;

class Out {
 public:
  void U32(uint32_t v) {
    for (int b = 0; b < 4; ++b) s_.push_back(static_cast<char>((v >> (8 * b)) & 0xff));
  }
  void U64(uint64_t v) {
    for (int b = 0; b < 8; ++b) s_.push_back(static_cast<char>((v >> (8 * b)) & 0xff));
  }
  void I32(int32_t v) { U32(static_cast<uint32_t>(v)); }
  void F32(float v) { U32(std::bit_cast<uint32_t>(v)); }
  void F64(double v) { U64(std::bit_cast<uint64_t>(v)); }
  void Str(std::string_view v) {
    U32(static_cast<uint32_t>(v.size()));
    s_.append(v);
  }
  std::string& str() { return s_; }

 private:
  std::string s_;
};

// Bounded reader; the first failure sticks and later reads give zeros.
class In {
 public:
  explicit In(std::string_view d) : d_(d) {}
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  size_t remaining() const { return d_.size() - pos_; }
  void Fail(std::string m) {
    if (error_.empty()) error_ = std::move(m);
  }
  uint32_t U32() { return static_cast<uint32_t>(Le(4)); }
  uint64_t U64() { return Le(8); }
  int32_t I32() { return static_cast<int32_t>(U32()); }
  float F32() { return std::bit_cast<float>(U32()); }
  double F64() { return std::bit_cast<double>(U64()); }
  std::string Str(const char* what) {
    const uint32_t n = U32();
    if (!ok()) return {};
    if (n > kMaxString || n > remaining()) {
      Fail(std::string(what) + ": string of " + std::to_string(n) + " bytes, " + std::to_string(remaining()) + " left");
      return {};
    }
    std::string s(d_.substr(pos_, n));
    pos_ += n;
    return s;
  }
  size_t Count(const char* what, size_t item_bytes) {
    const uint32_t n = U32();
    if (ok() && n > remaining() / item_bytes) {
      Fail(std::string(what) + ": count " + std::to_string(n) + " needs more than the " + std::to_string(remaining()) +
           " bytes left");
      return 0;
    }
    return ok() ? n : 0;
  }

 private:
  uint64_t Le(int bytes) {
    if (!ok()) return 0;
    if (remaining() < static_cast<size_t>(bytes)) {
      Fail("truncated: needs " + std::to_string(bytes) + " more bytes, " + std::to_string(remaining()) + " left");
      return 0;
    }
    uint64_t v = 0;
    for (int b = 0; b < bytes; ++b) v |= uint64_t(uint8_t(d_[pos_ + b])) << (8 * b);
    pos_ += bytes;
    return v;
  }
  std::string_view d_;
  size_t pos_ = 0;
  std::string error_;
};

uint64_t ReadLe(std::string_view b, size_t at, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= uint64_t(uint8_t(b[at + i])) << (8 * i);
  return v;
}

template <class T>
uint64_t HashRaw(const T* data, size_t count, uint64_t h) {
  return Fnv1a64(std::string_view(reinterpret_cast<const char*>(data), count * sizeof(T)), h);
}

}  // namespace

uint64_t DatabaseFingerprint(const MotionDatabase& db, const std::vector<uint8_t>& contact_mask) {
  uint64_t h = Fnv1a64("mograph database v1");
  h = HashRaw(&db.frame_time, 1, h);
  for (const core::Motion& m : db.clips) {
    const int64_t dims[3] = {m.num_frames(), m.num_joints(), m.num_slots()};
    h = HashRaw(dims, 3, h);
    h = HashRaw(m.rotations_data(), static_cast<size_t>(m.num_frames()) * m.num_joints(), h);
    h = HashRaw(m.translations_data(), static_cast<size_t>(m.num_frames()) * m.num_slots(), h);
  }
  const uint64_t mask_size = contact_mask.size();
  h = HashRaw(&mask_size, 1, h);
  return HashRaw(contact_mask.data(), contact_mask.size(), h);
}

std::string SerializeBuildPart(const BuildPart& part) {
  Out p;
  p.U32(static_cast<uint32_t>(part.minima.shard.index));
  p.U32(static_cast<uint32_t>(part.minima.shard.count));
  p.Str(SerializeBuildParams(part.params));
  p.U32(static_cast<uint32_t>(part.inputs.size()));
  for (const ClipSource& s : part.inputs) {
    p.Str(s.name);
    p.Str(s.path);
    p.U64(s.source_checksum);
    p.F64(s.source_fps);
  }
  p.U64(part.database_fingerprint);
  p.I32(part.minima.num_frames);
  p.Str(part.minima.mode_used);
  p.U64(static_cast<uint64_t>(part.minima.pairs_evaluated));
  p.F64(part.seconds);
  p.U32(static_cast<uint32_t>(part.minima.minima.size()));
  for (const TransitionMinimum& m : part.minima.minima) {
    p.I32(m.a);
    p.I32(m.b);
    p.F32(m.d);
  }
  Out h;
  h.str().append(kMagic, sizeof kMagic);
  h.U32(kBuildPartVersion);
  h.U32(kHeaderSize);
  h.U64(p.str().size());
  h.U64(Fnv1a64(p.str()));
  h.U64(Fnv1a64(h.str()));
  return h.str() + p.str();
}

Result<BuildPart> ParseBuildPart(std::string_view bytes, std::string_view name) {
  const std::string where = "build part: " + std::string(name) + ": ";
  auto corrupt = [&](const std::string& m) { return MakeError(ErrorCode::kCorrupt, where + m); };
  if (bytes.size() < kHeaderSize)
    return corrupt(bytes.empty() ? "empty file" : "truncated: expected at least 40 bytes, got " + std::to_string(bytes.size()));
  if (bytes.substr(0, 8) != std::string_view(kMagic, 8)) return corrupt("not a mograph build part (bad magic)");
  const uint32_t version = static_cast<uint32_t>(ReadLe(bytes, 8, 4));
  if (version != kBuildPartVersion)
    return corrupt("version " + std::to_string(version) + ", expected " + std::to_string(kBuildPartVersion));
  if (ReadLe(bytes, 12, 4) != kHeaderSize) return corrupt("header size " + std::to_string(ReadLe(bytes, 12, 4)) + ", expected 40");
  if (Fnv1a64(bytes.substr(0, 32)) != ReadLe(bytes, 32, 8)) return corrupt("header checksum mismatch");
  const uint64_t size = ReadLe(bytes, 16, 8);
  if (size != bytes.size() - kHeaderSize)
    return corrupt("truncated: expected " + std::to_string(size + kHeaderSize) + " bytes, got " + std::to_string(bytes.size()));
  const std::string_view payload = bytes.substr(kHeaderSize);
  if (Fnv1a64(payload) != ReadLe(bytes, 24, 8)) return corrupt("checksum mismatch");

  In r(payload);
  BuildPart part;
  part.minima.shard.index = static_cast<int>(r.U32());
  part.minima.shard.count = static_cast<int>(r.U32());
  const std::string params = r.Str("params");
  if (!r.ok()) return corrupt(r.error());
  auto p = ParseBuildParams(params);
  if (!p.ok()) return corrupt(p.error().message);
  part.params = std::move(p).value();
  const size_t inputs = r.Count("inputs", kMinInputBytes);
  for (size_t i = 0; i < inputs && r.ok(); ++i) {
    ClipSource s;
    s.name = r.Str("input name");
    s.path = r.Str("input path");
    s.source_checksum = r.U64();
    s.source_fps = r.F64();
    part.inputs.push_back(std::move(s));
  }
  part.database_fingerprint = r.U64();
  part.minima.num_frames = r.I32();
  part.minima.mode_used = r.Str("mode");
  part.minima.pairs_evaluated = static_cast<long long>(r.U64());
  part.seconds = r.F64();
  const size_t n = r.Count("minima", kMinimumBytes);
  if (!r.ok()) return corrupt(r.error());
  const auto& sh = part.minima.shard;
  if (sh.count < 1 || sh.index < 0 || sh.index >= sh.count)
    return corrupt("shard " + std::to_string(sh.index) + "/" + std::to_string(sh.count) + ": expected 0 <= index < count");
  if (part.minima.num_frames < 0) return corrupt("frames " + std::to_string(part.minima.num_frames) + ", expected >= 0");
  if (part.minima.mode_used != "dense" && part.minima.mode_used != "candidates")
    return corrupt("mode '" + part.minima.mode_used + "', expected dense or candidates");
  part.minima.minima.resize(n);
  for (size_t i = 0; i < n; ++i) {
    TransitionMinimum& m = part.minima.minima[i];
    m.a = r.I32();
    m.b = r.I32();
    m.d = r.F32();
    if (!(m.a >= 0 && m.a < m.b && m.b < part.minima.num_frames && std::isfinite(m.d) && m.d >= 0))
      return corrupt("minimum " + std::to_string(i) + ": (" + std::to_string(m.a) + ", " + std::to_string(m.b) + ", " +
                     std::to_string(m.d) + "), expected 0 <= a < b < " + std::to_string(part.minima.num_frames) +
                     " and a finite distance >= 0");
    if (i > 0) {
      const TransitionMinimum& q = part.minima.minima[i - 1];
      if (!(q.a < m.a || (q.a == m.a && q.b < m.b))) return corrupt("minimum " + std::to_string(i) + ": not sorted by (a, b)");
    }
  }
  if (!r.ok()) return corrupt(r.error());
  if (r.remaining() != 0) return corrupt(std::to_string(r.remaining()) + " unexpected bytes at the end");
  return part;
}

Status SaveBuildPart(const BuildPart& part, const std::filesystem::path& path) {
  return core::WriteFileAtomic(path, SerializeBuildPart(part));
}

Result<BuildPart> LoadBuildPart(const std::filesystem::path& path) {
  auto bytes = core::ReadFileToString(path, size_t{16} << 30);
  if (!bytes.ok()) return MakeError(bytes.error().code, "build part: " + bytes.error().message);
  return ParseBuildPart(bytes.value(), path.string());
}

Status CheckPartsJoin(const std::vector<BuildPart>& parts, const std::vector<std::string>& names) {
  auto bad = [&](size_t i, const std::string& m) {
    return MakeError(ErrorCode::kInvalidArgument, "build --merge: " + names[i] + ": " + m);
  };
  if (parts.empty()) return MakeError(ErrorCode::kInvalidArgument, "build --merge: no parts");
  if (names.size() != parts.size())
    return MakeError(ErrorCode::kInvalidArgument, "build --merge: expected one name per part");
  const BuildPart& ref = parts[0];
  const int count = ref.minima.shard.count;
  std::vector<int> owner(static_cast<size_t>(count), -1);
  const std::string ref_params = SerializeBuildParams(ref.params);
  for (size_t i = 0; i < parts.size(); ++i) {
    const BuildPart& p = parts[i];
    const std::string than = " than " + names[0];
    if (p.minima.shard.count != count)
      return bad(i, "shard " + std::to_string(p.minima.shard.index) + " of " + std::to_string(p.minima.shard.count) +
                        ", but " + names[0] + " is of " + std::to_string(count));
    if (owner[p.minima.shard.index] >= 0)
      return bad(i, "shard " + std::to_string(p.minima.shard.index) + "/" + std::to_string(count) + " again (also " +
                        names[owner[p.minima.shard.index]] + ")");
    owner[p.minima.shard.index] = static_cast<int>(i);
    if (SerializeBuildParams(p.params) != ref_params) return bad(i, "built with other params" + than);
    if (p.inputs.size() != ref.inputs.size())
      return bad(i, "built from " + std::to_string(p.inputs.size()) + " input files, " + names[0] + " from " +
                        std::to_string(ref.inputs.size()));
    for (size_t c = 0; c < p.inputs.size(); ++c) {
      const ClipSource &x = p.inputs[c], &y = ref.inputs[c];
      if (x.name != y.name || x.path != y.path || x.source_checksum != y.source_checksum)
        return bad(i, "input " + std::to_string(c + 1) + " is " + x.path + " (checksum " +
                          std::to_string(x.source_checksum) + "), in " + names[0] + " " + y.path + " (checksum " +
                          std::to_string(y.source_checksum) + ")");
    }
    if (p.database_fingerprint != ref.database_fingerprint || p.minima.num_frames != ref.minima.num_frames)
      return bad(i, "searched another database" + than + " (same files and params: another mograph version?)");
    if (p.minima.mode_used != ref.minima.mode_used)
      return bad(i, "mode " + p.minima.mode_used + ", " + names[0] + " " + ref.minima.mode_used);
  }
  for (int s = 0; s < count; ++s)
    if (owner[s] < 0)
      return MakeError(ErrorCode::kInvalidArgument, "build --merge: shard " + std::to_string(s) + "/" +
                                                        std::to_string(count) + " missing (" +
                                                        std::to_string(parts.size()) + " parts given)");
  return Status::Ok();
}

}  // namespace mg::graph
