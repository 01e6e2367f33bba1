// A graph file written by an older mograph loads with this one: the committed fixture
// tests/graph/fixtures/graph_v1_before_feat.graph (format version 1 as written before
// the optional FEAT and LAYO sections existed; fixtures/README.md says how it was made,
// from two clips of the built-in generated set) and the older build's own report of it
// (graph_v1_before_feat.build.json, `mograph build --json`).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <tuple>

#include "graph/graph_file.h"
#include "graph/synthesis.h"

namespace mg::graph {
namespace {

namespace fs = std::filesystem;

fs::path Fixture(const std::string& name) { return fs::path(MOGRAPH_SOURCE_DIR) / "tests" / "graph" / "fixtures" / name; }

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The integer after `"key": ` at or after `from` in the report's JSON text (-1 if absent).
long long IntAfter(const std::string& json, const std::string& key, size_t from = 0) {
  const size_t at = json.find("\"" + key + "\": ", from);
  if (at == std::string::npos) return -1;
  return std::stoll(json.substr(at + key.size() + 4));
}

// Section tags of a graph file, in order (header 40 bytes, then tag u32 + size u64 + bytes).
std::vector<std::string> SectionTags(const std::string& bytes) {
  std::vector<std::string> tags;
  for (size_t off = kGraphFileHeaderSize; off + 12 <= bytes.size();) {
    uint64_t size = 0;
    std::memcpy(&size, bytes.data() + off + 4, 8);  // little-endian host (x86-64)
    tags.push_back(bytes.substr(off, 4));
    off += 12 + size;
  }
  return tags;
}

TEST(OlderGraphFile, LoadsAsTheGraphTheOlderBuildReported) {
  const std::string bytes = ReadAll(Fixture("graph_v1_before_feat.graph"));
  const std::string report = ReadAll(Fixture("graph_v1_before_feat.build.json"));
  ASSERT_FALSE(bytes.empty()) << Fixture("graph_v1_before_feat.graph");
  ASSERT_FALSE(report.empty());
  // The fixture is what it claims: version 1, the five sections of that time only.
  uint32_t version = 0;
  std::memcpy(&version, bytes.data() + 8, 4);
  EXPECT_EQ(version, 1u);
  EXPECT_EQ(SectionTags(bytes), (std::vector<std::string>{"PARM", "SKEL", "CLIP", "TRAN", "STAT"}));

  auto loaded = ParseGraph(bytes, "graph_v1_before_feat.graph");
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  const MotionGraph& g = *loaded->graph;
  // The graph is rebuilt from the stored transitions: the same nodes and edges the older
  // build reported when it saved the file.
  EXPECT_EQ(g.num_nodes(), IntAfter(report, "nodes"));
  EXPECT_EQ(g.num_edges(), IntAfter(report, "edges"));
  EXPECT_EQ(static_cast<long long>(g.transitions().size()), IntAfter(report, "kept", report.find("\"transitions\": {")));
  EXPECT_EQ(loaded->report.nodes, IntAfter(report, "nodes"));
  EXPECT_EQ(loaded->report.frames_kept, IntAfter(report, "kept", report.find("\"frames\": {")));
  EXPECT_EQ(g.database().skeleton->num_joints(), IntAfter(report, "joints"));
  EXPECT_EQ(g.window_frames(), IntAfter(report, "window_frames"));
  EXPECT_DOUBLE_EQ(loaded->params.fps, 12.0);

  // No FEAT section: the serving bundle builds the motion-matching tables.
  EXPECT_EQ(loaded->matching, nullptr);
  const ServingGraphPtr serving = ServingGraph::Make(loaded->graph, loaded->matching);
  EXPECT_NE(serving->matching(), nullptr) << serving->matching_error();

  // It serves: a graph search walk and a motion-matching walk along a path (cm).
  SynthesisRequest r;
  r.path = {{0, 0}, {300, 0}, {300, 200}};
  r.deadline_ms = 10000;
  auto walk = Synthesize(*serving, r);
  ASSERT_TRUE(walk.ok()) << walk.error().message;
  EXPECT_GT(walk->motion.num_frames(), 30);
  EXPECT_GT(walk->report.progress, 0.5);
  r.method = SynthesisMethod::kMotionMatching;
  auto mm = Synthesize(*serving, r);
  ASSERT_TRUE(mm.ok()) << mm.error().message;
  EXPECT_GT(mm->motion.num_frames(), 30);

  // Saved by this version and read back: the same graph.
  auto again = ParseGraph(SerializeGraph(g, loaded->params, loaded->report));
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_EQ(again->graph->num_nodes(), g.num_nodes());
  EXPECT_EQ(again->graph->num_edges(), g.num_edges());
  ASSERT_EQ(again->graph->transitions().size(), g.transitions().size());
  for (size_t i = 0; i < g.transitions().size(); ++i) {
    const Transition &a = g.transitions()[i], &b = again->graph->transitions()[i];
    EXPECT_EQ(std::tie(a.from_clip, a.from_frame, a.to_clip, a.to_frame, a.cost),
              std::tie(b.from_clip, b.from_frame, b.to_clip, b.to_frame, b.cost));
  }
}

// The fixture with one payload byte changed is refused (its checksums still guard it).
TEST(OlderGraphFile, DamagedCopyIsRefused) {
  std::string bytes = ReadAll(Fixture("graph_v1_before_feat.graph"));
  ASSERT_GT(bytes.size(), 1000u);
  bytes[bytes.size() / 2] ^= 0x20;
  auto loaded = ParseGraph(bytes, "damaged.graph");
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.error().message.find("checksum"), std::string::npos) << loaded.error().message;
}

}  // namespace
}  // namespace mg::graph
