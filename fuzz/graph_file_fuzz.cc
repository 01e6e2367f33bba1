// libFuzzer target for graph files (graph/graph_file.h ParseGraph: the server loads
// graph files from its data directory, and `mograph info` reads any file it is given).
//
// The header carries two FNV-1a checksums and the payload size, so nearly every
// mutation of a real file fails at "checksum mismatch". Each input is therefore parsed
// twice:
//   1. as is (magic, version, sizes, checksums: the header checks);
//   2. with the payload size set to the bytes after the header and both checksums
//      recomputed, so the mutation reaches the section and body parsers.
// Properties checked:
// - ParseGraph never crashes, hangs, trips ASan/UBSan or allocates much more than the
//   input (run with -rss_limit_mb / -malloc_limit_mb);
// - every rejection has code kCorrupt and starts with "graph file: ";
// - whatever it accepts serialises back to bytes that parse again and serialise to the
//   same bytes (SerializeGraph(ParseGraph(x)) is a fixed point after one step).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "graph/feature_search.h"
#include "graph/graph_file.h"

namespace {

[[noreturn]] void Die(const char* what, const std::string& detail) {
  std::fprintf(stderr, "graph_file_fuzz: %s\n%s\n", what, detail.c_str());
  std::abort();
}

void PutU64(std::string& b, size_t at, uint64_t v) {
  for (int k = 0; k < 8; ++k) b[at + k] = static_cast<char>((v >> (8 * k)) & 0xff);
}

// Payload size (bytes 16..23), payload checksum (24..31), header checksum (32..39).
std::string WithValidHeader(std::string_view bytes) {
  std::string b(bytes);
  const size_t h = mg::graph::kGraphFileHeaderSize;
  PutU64(b, 16, b.size() - h);
  PutU64(b, 24, mg::graph::Fnv1a64(std::string_view(b).substr(h)));
  PutU64(b, 32, mg::graph::Fnv1a64(std::string_view(b).substr(0, 32)));
  return b;
}

void Check(std::string_view bytes) {
  auto first = mg::graph::ParseGraph(bytes, "fuzz");
  if (!first.ok()) {
    if (first.error().code != mg::ErrorCode::kCorrupt) Die("rejection with a code other than kCorrupt", first.error().message);
    if (first.error().message.rfind("graph file: fuzz: ", 0) != 0)
      Die("error message without the 'graph file: fuzz: ' prefix", first.error().message);
    return;
  }
  // Written with the features it stored (the bundle's, when a server rewrites it).
  const std::string written = mg::graph::SerializeGraph(*first->graph, first->params, first->report,
                                                        first->matching ? &first->matching->features : nullptr);
  auto second = mg::graph::ParseGraph(written, "rewritten");
  if (!second.ok()) Die("SerializeGraph output does not parse", second.error().message);
  const std::string again = mg::graph::SerializeGraph(*second->graph, second->params, second->report,
                                                      second->matching ? &second->matching->features : nullptr);
  if (again != written) Die("serialise -> parse -> serialise changed the bytes", "");
  if (second->graph->num_nodes() != first->graph->num_nodes() || second->graph->num_edges() != first->graph->num_edges())
    Die("round trip changed the graph's size", "");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  Check(bytes);
  if (size >= mg::graph::kGraphFileHeaderSize) {
    const std::string patched = WithValidHeader(bytes);
    if (patched != bytes) Check(patched);
  }
  return 0;
}
