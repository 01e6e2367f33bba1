// The sharded build as a user runs it (real processes): `mograph build --shard I/N`
// parts joined by `mograph build --merge` give the graph file of a one-machine build
// (every section byte for byte, the stats section equal except its timings), with the
// shard from --shard, a Slurm array or a Kubernetes Indexed Job; merges of parts that
// do not belong together are refused with the part named and nothing written.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tests/tools/cli_process.h"

namespace mg {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::Proc;
using test::RunMograph;
using test::SlurpFile;

// Sections of a graph file (graph/graph_file.h layout): tag -> content.
std::map<std::string, std::string> Sections(const std::string& bytes) {
  std::map<std::string, std::string> out;
  auto u64 = [&](size_t at) {
    uint64_t v = 0;
    for (int b = 0; b < 8; ++b) v |= uint64_t(uint8_t(bytes[at + b])) << (8 * b);
    return v;
  };
  size_t pos = 40;
  while (pos + 12 <= bytes.size()) {
    const std::string tag = bytes.substr(pos, 4);
    const uint64_t size = u64(pos + 4);
    out[tag] = bytes.substr(pos + 12, size);
    pos += 12 + size;
  }
  return out;
}

json InfoWithoutTimings(const std::string& graph) {
  const Proc r = RunMograph({"info", graph, "--json"});
  EXPECT_EQ(r.status, 0) << r.err;
  json j = json::parse(r.out);
  j.erase("file");
  j.erase("stages");
  j.erase("total_seconds");
  return j;
}

void ExpectSameGraph(const std::string& merged, const std::string& whole) {
  const auto a = Sections(SlurpFile(merged)), b = Sections(SlurpFile(whole));
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [tag, content] : b) {
    ASSERT_TRUE(a.count(tag)) << tag;
    if (tag == "STAT") continue;
    EXPECT_TRUE(a.at(tag) == content) << "section " << tag << " differs";
  }
  EXPECT_EQ(InfoWithoutTimings(merged), InfoWithoutTimings(whole));
}

// Exit 1 and one error line (after any progress lines), containing `fragment`.
void ExpectFailure(const Proc& r, const std::string& fragment) {
  EXPECT_EQ(r.status, 1) << fragment;
  const size_t at = r.err.find("mograph: error: ");
  ASSERT_NE(at, std::string::npos) << r.err;
  const std::string line = r.err.substr(at);
  EXPECT_NE(line.find(fragment), std::string::npos) << r.err;
  EXPECT_EQ(std::count(line.begin(), line.end(), '\n'), 1) << r.err;
}

class ShardBuildTest : public ::testing::Test {
 protected:
  static fs::path Dir() { return test::TempDir() / "shard_build"; }
  // Builds `bvh` whole and in `count` shards (shard 1 from a Slurm array, shard 2 from
  // an Indexed Job when present) and checks the merge against the whole build.
  static void WholeAndSharded(const std::string& bvh, const std::string& name, int count,
                              const std::vector<std::string>& params) {
    const fs::path dir = Dir() / name;
    fs::create_directories(dir);
    std::vector<std::string> whole = {"build", "--bvh", bvh, "--out", (dir / "whole.graph").string()};
    whole.insert(whole.end(), params.begin(), params.end());
    const Proc w = RunMograph(whole);
    ASSERT_EQ(w.status, 0) << w.err;
    for (int i = 0; i < count; ++i) {
      std::vector<std::string> args = {"build", "--bvh", bvh, "--out",
                                       (dir / "parts" / ("part-" + std::to_string(i) + ".mgpart")).string(), "--json"};
      args.insert(args.end(), params.begin(), params.end());
      std::vector<std::pair<std::string, std::string>> env;
      if (i == 1) {
        args.insert(args.end(), {"--shard", "env"});
        env = {{"SLURM_ARRAY_TASK_ID", "1"}, {"SLURM_ARRAY_TASK_COUNT", std::to_string(count)}};
      } else if (i == 2) {
        args.insert(args.end(), {"--shard", "env", "--shard-count", std::to_string(count)});
        env = {{"JOB_COMPLETION_INDEX", "2"}};
      } else {
        args.insert(args.end(), {"--shard", std::to_string(i) + "/" + std::to_string(count)});
      }
      const Proc s = RunMograph(args, env);
      ASSERT_EQ(s.status, 0) << s.err;
      const json j = json::parse(s.out);
      EXPECT_EQ(j["shard"], std::to_string(i) + "/" + std::to_string(count));
      EXPECT_GT(j["minima"].get<int>(), 0) << "shard " << i;
    }
    const Proc m = RunMograph({"build", "--merge", (dir / "parts").string(), "--out", (dir / "merged.graph").string()});
    ASSERT_EQ(m.status, 0) << m.err;
    ExpectSameGraph((dir / "merged.graph").string(), (dir / "whole.graph").string());
  }
};

TEST_F(ShardBuildTest, MergedEqualsOneMachineOnTheGeneratedSet) {
  fs::create_directories(Dir() / "gen");
  ASSERT_EQ(RunMograph({"generate", "--out", (Dir() / "gen").string()}).status, 0);
  WholeAndSharded((Dir() / "gen").string(), "gen3", 3, {});
  WholeAndSharded((Dir() / "gen").string(), "gen2", 2, {"--threshold", "0.05", "--no-contacts"});
}

TEST_F(ShardBuildTest, MergedEqualsOneMachineOnRealClips) {
  const fs::path daz = test::DataDir() / "cmu_daz";
  if (!fs::is_directory(daz)) MOGRAPH_DATA_MISSING() << "no " << daz;
  WholeAndSharded(daz.string(), "daz", 4, {});
}

TEST_F(ShardBuildTest, RefusesPartsThatDoNotJoin) {
  const fs::path dir = Dir() / "refuse";
  fs::create_directories(dir / "clips");
  ASSERT_EQ(RunMograph({"generate", "--out", (dir / "clips").string()}).status, 0);
  const std::string clips = (dir / "clips").string();
  auto part = [&](const std::string& shard, const std::string& file, std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"build", "--bvh", clips, "--shard", shard, "--out", (dir / file).string()};
    args.insert(args.end(), extra.begin(), extra.end());
    const Proc r = RunMograph(args);
    EXPECT_EQ(r.status, 0) << r.err;
  };
  part("0/2", "p0.mgpart");
  part("1/2", "p1.mgpart");
  part("1/2", "other.mgpart", {"--threshold", "0.05"});
  part("1/3", "three.mgpart");
  const std::string out = (dir / "out.graph").string();
  auto merge = [&](std::vector<std::string> parts) {
    std::vector<std::string> args = {"build", "--merge"};
    for (const std::string& p : parts) args.push_back((dir / p).string());
    args.insert(args.end(), {"--out", out});
    return RunMograph(args);
  };
  ExpectFailure(merge({"p0.mgpart"}), "shard 1/2 missing");
  ExpectFailure(merge({"p0.mgpart", "other.mgpart"}), "other.mgpart: built with other params than");
  ExpectFailure(merge({"p0.mgpart", "three.mgpart"}), "three.mgpart: shard 1 of 3");
  ExpectFailure(merge({"p0.mgpart", "p1.mgpart", "p1.mgpart"}), "shard 1/2 again");
  std::string bytes = SlurpFile(dir / "p1.mgpart");
  bytes[bytes.size() / 2] ^= 0x40;
  test::WriteTextFile(dir / "bad.mgpart", bytes);
  ExpectFailure(merge({"p0.mgpart", "bad.mgpart"}), "bad.mgpart: checksum mismatch");
  ExpectFailure(merge({"none.mgpart"}), "none.mgpart");
  // An input file changed after the shards ran.
  const fs::path first = *fs::directory_iterator(dir / "clips");
  test::WriteTextFile(first, SlurpFile(first) + "\n");
  ExpectFailure(merge({"p0.mgpart", "p1.mgpart"}), "changed since the shards ran");
  EXPECT_FALSE(fs::exists(out));

  ExpectFailure(RunMograph({"build", "--bvh", clips, "--shard", "env", "--out", (dir / "x.mgpart").string()}),
                "--shard env: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set");
  ExpectFailure(RunMograph({"build", "--bvh", clips, "--shard", "2/2", "--out", (dir / "x.mgpart").string()}),
                "--shard: expected I/N with 0 <= I < N");
  ExpectFailure(RunMograph({"build", "--bvh", clips, "--shard", "0/2", "--mode", "candidates", "--out",
                            (dir / "x.mgpart").string()}),
                "use the dense mode for a sharded build");
  EXPECT_FALSE(fs::exists(dir / "x.mgpart"));
}

}  // namespace
}  // namespace mg
