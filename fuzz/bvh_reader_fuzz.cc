// libFuzzer target for the BVH reader (untrusted input). Properties checked:
// - ParseBvh never crashes, hangs, leaks or trips ASan/UBSan, whatever the bytes;
// - whatever it accepts, FormatBvh writes text that ParseBvh accepts again, with the
//   same joints (names, parents, channels, End Sites) and frame count;
// - every rejection carries the "bvh: <source>: " prefix;
// - the MOTION rows read in pieces (BvhReadOptions::motion_chunk_bytes, 1..64 bytes from
//   the input's size) give the one pass's result: its error message, or its bits.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>

#include "core/bvh_reader.h"
#include "core/bvh_writer.h"

namespace {

[[noreturn]] void Die(const char* what, const std::string& detail) {
  std::fprintf(stderr, "bvh_reader_fuzz: %s\n%s\n", what, detail.c_str());
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto first = mg::core::ParseBvh(text, "fuzz");
  mg::core::BvhReadOptions pieces;
  pieces.motion_chunk_bytes = 1 + size % 64;
  auto cut = mg::core::ParseBvh(text, "fuzz", pieces);
  if (cut.ok() != first.ok() || (!first.ok() && cut.error().message != first.error().message))
    Die("the rows in pieces give another result than the one pass",
        (first.ok() ? std::string("accepted") : first.error().message) + "\n--- in pieces:\n" +
            (cut.ok() ? std::string("accepted") : cut.error().message));
  if (first.ok()) {
    const size_t f = static_cast<size_t>(first->num_frames());
    // memcmp of 0 bytes may still not be given a null pointer (a motion of 0 frames).
    const auto same = [](const void* x, const void* y, size_t n) { return n == 0 || std::memcmp(x, y, n) == 0; };
    if (cut->num_frames() != first->num_frames() ||
        !same(cut->rotations_data(), first->rotations_data(), f * first->num_joints() * sizeof(*first->rotations_data())) ||
        !same(cut->translations_data(), first->translations_data(),
              f * first->num_slots() * sizeof(*first->translations_data())))
      Die("the rows in pieces give other values than the one pass", std::to_string(f) + " frames");
  }
  if (!first.ok()) {
    if (first.error().message.rfind("bvh: fuzz: ", 0) != 0)
      Die("error message without the source prefix", first.error().message);
    return 0;
  }
  const std::string written = mg::core::FormatBvh(*first);
  auto second = mg::core::ParseBvh(written, "rewritten");
  if (!second.ok()) Die("FormatBvh output does not parse", second.error().message + "\n--- text:\n" + written);
  const mg::core::Skeleton& a = first->skeleton();
  const mg::core::Skeleton& b = second->skeleton();
  if (second->num_frames() != first->num_frames() || b.num_joints() != a.num_joints() ||
      b.num_channels() != a.num_channels())
    Die("round trip changed the layout", written);
  for (int j = 0; j < a.num_joints(); ++j)
    if (a.joint(j).name != b.joint(j).name || a.parent(j) != b.parent(j) || a.joint(j).channels != b.joint(j).channels ||
        a.joint(j).end_site.has_value() != b.joint(j).end_site.has_value())
      Die("round trip changed a joint", a.joint(j).name);
  return 0;
}
