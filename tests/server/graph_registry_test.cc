#include "server/graph_registry.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "core/file_io.h"
#include "core/locomotion_generator.h"
#include "graph/feature_search.h"
#include "graph/synthesis.h"
#include "server/build_job.h"
#include "test_data.h"

namespace mg::server {
namespace {

void Quiet(std::string_view) {}

ClipLoader GeneratedLoader(std::function<void()> during = nullptr) {
  return [during](const std::atomic<bool>*) -> Result<LoadedClips> {
    if (during) during();
    LoadedClips out;
    out.clips = core::GenerateLocomotionSet();
    return out;
  };
}

TEST(BuildStageProgress, MonotoneOverStages) {
  double last = 0;
  for (const char* stage : {"hygiene", "resample", "database", "contacts", "transitions", "graph"}) {
    for (double f : {0.0, 0.5, 1.0}) {
      const double p = BuildStageProgress(stage, f);
      EXPECT_GE(p, last) << stage << " " << f;
      last = p;
    }
  }
  EXPECT_NEAR(last, 0.95, 1e-12);
  EXPECT_LT(BuildStageProgress("no such stage", 0.5), 0);
}

// A graph entry's info as these tests create it.
api::GraphInfo TestGraphInfo(const std::string& name) {
  api::GraphInfo info;
  info.name = name;
  info.origin = "test";
  return info;
}

// The tables a request reads are built when the graph is served, built (Complete)
// or loaded (Open), before any request: a snapshot carries them, every request on
// the graph shares the same ones, and a loaded graph's are those of the built one.
void ExpectTablesBuilt(const graph::ServingGraph& s) {
  const graph::MotionGraph& g = s.graph();
  const graph::SearchTables& t = s.search_tables();
  ASSERT_EQ(t.node_sample.size(), static_cast<size_t>(g.num_nodes()));
  EXPECT_GT(t.reach_frames, 0);
  EXPECT_EQ(t.reach.size(), static_cast<size_t>(g.num_nodes()) * (t.reach_frames + 1));
  ASSERT_NE(s.matching(), nullptr) << s.matching_error();
  EXPECT_EQ(s.matching()->features.num_frames, g.database().num_frames());
  EXPECT_GT(s.matching()->index.size(), 0);
}

TEST(GraphRegistry, ServedGraphsCarryTheirTablesFromTheStart) {
  const auto dir = test::TempDir() / "registry_tables";
  auto reg = GraphRegistry::Open(dir, Quiet);
  ASSERT_TRUE(reg.ok()) << reg.error().message;
  api::GraphInfo info = TestGraphInfo("gen");
  auto entry = (*reg)->Create(info);
  ASSERT_TRUE(entry.ok());
  RunBuildJob(**reg, entry.value(), GeneratedLoader(), Quiet);
  const GraphSnapshot built = GraphRegistry::Snapshot(**entry);
  ASSERT_NE(built.serving, nullptr) << built.info.error;
  ExpectTablesBuilt(*built.serving);
  // Two requests: the same bundle, hence the same tables, and the same walk.
  const GraphSnapshot first = GraphRegistry::Snapshot(**entry), second = GraphRegistry::Snapshot(**entry);
  EXPECT_EQ(first.serving, second.serving);
  EXPECT_EQ(&first.serving->search_tables(), &second.serving->search_tables());
  EXPECT_EQ(first.serving->matching(), second.serving->matching());
  graph::SynthesisRequest r;
  const double bl = first.serving->graph().database().skeleton->CharacteristicLength();
  r.path = {{0, 0}, {0, 4 * bl}};
  auto a = graph::Synthesize(*first.serving, r), b = graph::Synthesize(*second.serving, r);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->walk.edges, b->walk.edges);

  // Loaded from its file by a new registry: tables built at Open, the stored features.
  auto again = GraphRegistry::Open(dir, Quiet);
  ASSERT_TRUE(again.ok());
  const GraphSnapshot loaded = GraphRegistry::Snapshot(*(*again)->Find("gen"));
  ASSERT_NE(loaded.serving, nullptr) << loaded.info.error;
  ExpectTablesBuilt(*loaded.serving);
  EXPECT_EQ(loaded.serving->matching()->features.raw, built.serving->matching()->features.raw);
  EXPECT_EQ(loaded.serving->search_tables().reach, built.serving->search_tables().reach);
  EXPECT_EQ(loaded.serving->search_tables().sample_arc, built.serving->search_tables().sample_arc);
}

TEST(GraphRegistry, BuildSaveReloadAndCancel) {
  const auto dir = test::TempDir() / "registry";
  auto reg = GraphRegistry::Open(dir, Quiet);
  ASSERT_TRUE(reg.ok()) << reg.error().message;

  api::GraphInfo info = TestGraphInfo("gen");
  auto entry = (*reg)->Create(info);
  ASSERT_TRUE(entry.ok());
  const std::string id = (*entry)->id;
  EXPECT_EQ((*reg)->Find("gen"), entry.value());
  EXPECT_EQ((*reg)->Find(id), entry.value());
  EXPECT_FALSE((*reg)->Create(info).ok());  // name taken
  RunBuildJob(**reg, entry.value(), GeneratedLoader(), Quiet);
  GraphSnapshot snap = GraphRegistry::Snapshot(**entry);
  ASSERT_EQ(snap.info.status, api::GraphStatus::kReady) << snap.info.error;
  ASSERT_NE(snap.serving, nullptr);
  EXPECT_TRUE(std::filesystem::exists(dir / (id + ".graph")));
  EXPECT_TRUE(std::filesystem::exists(dir / (id + ".png")));

  // Cancel while the build is under way (the loader plays the DELETE arriving).
  info.name = "cancelled";
  auto doomed = (*reg)->Create(info);
  ASSERT_TRUE(doomed.ok());
  std::shared_ptr<GraphEntry> d = doomed.value();
  RunBuildJob(**reg, d, GeneratedLoader([d] { d->cancel.store(true); }), Quiet);
  snap = GraphRegistry::Snapshot(*d);
  EXPECT_EQ(snap.info.status, api::GraphStatus::kFailed);
  EXPECT_EQ(snap.info.error, "cancelled");
  EXPECT_FALSE(std::filesystem::exists(dir / (d->id + ".graph")));

  // Removed mid-build: nothing is left behind.
  info.name = "removed";
  auto gone = (*reg)->Create(info);
  ASSERT_TRUE(gone.ok());
  GraphRegistry* r = reg->get();
  const std::string gone_id = (*gone)->id;
  RunBuildJob(**reg, gone.value(), GeneratedLoader([r, gone_id] { ASSERT_TRUE(r->Remove(gone_id).ok()); }), Quiet);
  for (const char* ext : {".json", ".graph", ".png"})
    EXPECT_FALSE(std::filesystem::exists(dir / (gone_id + ext))) << ext;
  EXPECT_EQ((*reg)->Find(gone_id), nullptr);

  // Reopen: the ready graph loads, the failed one stays failed.
  auto again = GraphRegistry::Open(dir, Quiet);
  ASSERT_TRUE(again.ok());
  auto e = (*again)->Find("gen");
  ASSERT_NE(e, nullptr);
  snap = GraphRegistry::Snapshot(*e);
  EXPECT_EQ(snap.info.status, api::GraphStatus::kReady);
  ASSERT_NE(snap.serving, nullptr);
  EXPECT_EQ(snap.serving->graph().num_nodes(), GraphRegistry::Snapshot(**entry).serving->graph().num_nodes());
  EXPECT_EQ(snap.info.report->transitions, GraphRegistry::Snapshot(**entry).info.report->transitions);
  ASSERT_NE(snap.png, nullptr);
  EXPECT_EQ(GraphRegistry::Snapshot(*(*again)->Find("cancelled")).info.status, api::GraphStatus::kFailed);
  auto counts = (*again)->counts();
  EXPECT_EQ(counts.ready, 1);
  EXPECT_EQ(counts.failed, 1);

  // A flipped byte: refused.
  auto bytes = core::ReadFileToString(dir / (id + ".graph"));
  ASSERT_TRUE(bytes.ok());
  std::string b = bytes.value();
  b[b.size() - 3] ^= 0x01;
  ASSERT_TRUE(core::WriteFileAtomic(dir / (id + ".graph"), b).ok());
  std::vector<std::string> log;
  auto third = GraphRegistry::Open(dir, [&log](std::string_view l) { log.emplace_back(l); });
  ASSERT_TRUE(third.ok());
  snap = GraphRegistry::Snapshot(*(*third)->Find(id));
  EXPECT_EQ(snap.info.status, api::GraphStatus::kFailed);
  EXPECT_EQ(snap.serving, nullptr);
  bool refused = false;
  for (const auto& l : log) refused = refused || l.find("refusing graph " + id) != std::string::npos;
  EXPECT_TRUE(refused);
}

}  // namespace
}  // namespace mg::server
