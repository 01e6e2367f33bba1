// `mograph batch` as a user runs it (real processes): one BVH + report per job equal
// to `mograph synth` on the same request, failures logged while the others finish
// (exit 3), resuming (complete jobs skipped; a missing report, a changed BVH, a
// changed line or a left-over temp file redone / removed), shards (explicit, Slurm
// array and Kubernetes Indexed Job environments) that together give the unsharded
// outputs, and the fatal errors (exit 1, one line).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/bvh_reader.h"
#include "tests/tools/cli_process.h"

namespace mg {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::Proc;
using test::RunMograph;
using test::SlurpFile;
using test::WriteTextFile;

// Lines of a JSON-lines file, parsed.
std::vector<json> JsonLines(const std::string& text) {
  std::vector<json> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) out.push_back(json::parse(line));
  return out;
}

json LastLine(const std::string& text) {
  auto lines = JsonLines(text);
  return lines.empty() ? json() : lines.back();
}

std::set<std::string> Names(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

class BatchTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(test::TempDir() / "batch");
    fs::create_directories(*dir_ / "gen");
    const Proc gen = RunMograph({"generate", "--out", (*dir_ / "gen").string()});
    ASSERT_EQ(gen.status, 0) << gen.err;
    const Proc build = RunMograph({"build", "--bvh", (*dir_ / "gen").string(), "--out", Graph()});
    ASSERT_EQ(build.status, 0) << build.err;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string Graph() { return (*dir_ / "gen.graph").string(); }
  static fs::path Dir() { return *dir_; }
  // Jobs in the generated set's centimetres; long deadlines so no search is cut short
  // (the outputs are then deterministic and comparable across runs).
  static std::string Jobs(const std::string& name, const std::vector<std::string>& lines) {
    std::string text;
    for (const std::string& l : lines) text += l + "\n";
    const fs::path p = *dir_ / name;
    WriteTextFile(p, text);
    return p.string();
  }
  static std::vector<std::string> GoodAndBad() {
    return {R"({"id": "straight", "path": [[0, 0], [0, 600]], "deadline_ms": 60000})",
            R"({"path": [[0, 0], [300, 300], [600, 300]], "deadline_ms": 60000, "seed": 1})",
            "",
            R"({"path": [[0, 0], [0, 600]], "deadline_ms": )",
            R"({"id": "badclip", "path": [[0, 0], [0, 600]], "start": {"clip": "no_such_clip"}})",
            R"({"id": "straight", "path": [[0, 0], [0, 100]]})",
            R"({"id": "timed", "path": [[0, 0], [0, 600]], "constraints": {"duration_s": 4}, "fps": 60, )"
            R"("deadline_ms": 60000})"};
  }
  static fs::path* dir_;
};
fs::path* BatchTest::dir_ = nullptr;

TEST_F(BatchTest, WritesEachJobLogsFailuresAndResumes) {
  std::vector<std::string> lines = GoodAndBad();
  const std::string jobs = Jobs("jobs.jsonl", lines);
  const fs::path out = Dir() / "out";
  const Proc r = RunMograph({"batch", "--graph", Graph(), "--jobs", jobs, "--out", out.string(), "--threads", "2"});
  EXPECT_EQ(r.status, 3) << r.err;  // some jobs failed, the others finished
  const json sum = json::parse(r.out);
  EXPECT_EQ(sum["event"], "summary");
  EXPECT_EQ(sum["jobs"], 6);
  EXPECT_EQ(sum["ok"], 3);
  EXPECT_EQ(sum["failed"], 3);
  EXPECT_EQ(sum["skipped"], 0);
  EXPECT_EQ(sum["shard"], "0/1");

  // Outputs: ok jobs only, named by id or line number; no temp files.
  EXPECT_EQ(Names(out), (std::set<std::string>{"straight.bvh", "straight.json", "line_000002.bvh", "line_000002.json",
                                               "timed.bvh", "timed.json", "log.shard-0-of-1.jsonl"}));
  const std::vector<json> log = JsonLines(SlurpFile(out / "log.shard-0-of-1.jsonl"));
  ASSERT_EQ(log.size(), 8u);  // start, 6 jobs, summary
  EXPECT_EQ(log.front()["event"], "start");
  EXPECT_EQ(log.back(), sum);
  std::map<int, json> by_line;
  for (const json& l : log)
    if (l["event"] == "job") by_line[l["line"].get<int>()] = l;
  ASSERT_EQ(by_line.size(), 6u);
  EXPECT_EQ(by_line[1]["status"], "ok");
  EXPECT_EQ(by_line[2]["id"], "line_000002");
  EXPECT_NE(by_line[4]["error"].get<std::string>().find("line 4: malformed JSON"), std::string::npos) << by_line[4];
  EXPECT_NE(by_line[5]["error"].get<std::string>().find("line 5: start.clip: unknown clip 'no_such_clip'"),
            std::string::npos)
      << by_line[5];
  EXPECT_EQ(by_line[6]["error"], "line 6: id: 'straight' already used at line 1");
  EXPECT_EQ(by_line[7]["status"], "ok");

  // The same request through `mograph synth` gives the same bytes and report.
  const std::string path = (Dir() / "straight_path.json").string();
  WriteTextFile(path, "[[0, 0], [0, 600]]");
  const std::string synth_bvh = (Dir() / "synth.bvh").string(), synth_rep = (Dir() / "synth.json").string();
  const Proc s = RunMograph({"synth", "--graph", Graph(), "--path", path, "--out", synth_bvh, "--report", synth_rep,
                             "--deadline-ms", "60000"});
  ASSERT_EQ(s.status, 0) << s.err;
  EXPECT_EQ(SlurpFile(out / "straight.bvh"), SlurpFile(synth_bvh));
  json rep = json::parse(SlurpFile(out / "straight.json"));
  const json job = rep["job"];
  EXPECT_EQ(job["id"], "straight");
  EXPECT_EQ(job["line"], 1);
  EXPECT_EQ(job["bvh_bytes"].get<size_t>(), SlurpFile(out / "straight.bvh").size());
  json synth_report = json::parse(SlurpFile(synth_rep));
  rep.erase("job");
  rep["search"].erase("seconds");
  synth_report["search"].erase("seconds");
  EXPECT_EQ(rep, synth_report);
  auto timed = core::ReadBvhFile(out / "timed.bvh");
  ASSERT_TRUE(timed.ok()) << timed.error().message;
  EXPECT_NEAR(timed->fps(), 60, 1e-6);
  EXPECT_NEAR(timed->duration(), 4.0, 1.0 / 60 + 1e-6);

  // Rerun: everything complete is skipped and left as it is.
  const std::string straight_before = SlurpFile(out / "straight.bvh");
  const auto mtime = fs::last_write_time(out / "timed.json");
  const Proc again = RunMograph({"batch", "--graph", Graph(), "--jobs", jobs, "--out", out.string()});
  EXPECT_EQ(again.status, 3) << again.err;
  json s2 = json::parse(again.out);
  EXPECT_EQ(s2["skipped"], 3);
  EXPECT_EQ(s2["ok"], 0);
  EXPECT_EQ(s2["failed"], 3);
  EXPECT_EQ(fs::last_write_time(out / "timed.json"), mtime);

  // Partial or stale outputs are redone: a missing report (the BVH was renamed into
  // place, the report not yet), a BVH that differs from what its report records, a
  // changed request line; a temp file of a killed run is removed.
  const json line2_checksum = json::parse(SlurpFile(out / "line_000002.json"))["job"]["request_fnv1a64"];
  fs::remove(out / "straight.json");
  WriteTextFile(out / "timed.bvh", "HIERARCHY\n");
  WriteTextFile(out / "timed.json.tmp.12345.0", "{\"half\": ");
  lines[1] = R"({"path": [[0, 0], [300, 300], [600, 300]], "deadline_ms": 60000, "seed": 2})";
  Jobs("jobs.jsonl", lines);
  const Proc third = RunMograph({"batch", "--graph", Graph(), "--jobs", jobs, "--out", out.string()});
  EXPECT_EQ(third.status, 3) << third.err;
  json s3 = json::parse(third.out);
  EXPECT_EQ(s3["ok"], 3) << third.err;
  EXPECT_EQ(s3["skipped"], 0);
  EXPECT_EQ(SlurpFile(out / "straight.bvh"), straight_before);
  EXPECT_TRUE(core::ReadBvhFile(out / "timed.bvh").ok());
  EXPECT_FALSE(fs::exists(out / "timed.json.tmp.12345.0"));
  EXPECT_NE(json::parse(SlurpFile(out / "line_000002.json"))["job"]["request_fnv1a64"], line2_checksum);
  EXPECT_EQ(LastLine(SlurpFile(out / "log.shard-0-of-1.jsonl")), s3);
  // All good lines only: exit 0.
  const std::string good = Jobs("good.jsonl", {lines[0], lines[1], lines[6]});
  const Proc fine = RunMograph({"batch", "--graph", Graph(), "--jobs", good, "--out", (Dir() / "good").string()});
  EXPECT_EQ(fine.status, 0) << fine.err;
  EXPECT_EQ(json::parse(fine.out)["ok"], 3);
}

TEST_F(BatchTest, ShardsTogetherGiveTheWholeRun) {
  std::vector<std::string> lines;
  for (int i = 0; i < 5; ++i)
    lines.push_back(R"({"path": [[0, 0], [)" + std::to_string(100 * i) + R"(, 500]], "deadline_ms": 60000})");
  const std::string jobs = Jobs("five.jsonl", lines);
  const fs::path whole = Dir() / "whole", sharded = Dir() / "sharded";
  const Proc w = RunMograph({"batch", "--graph", Graph(), "--jobs", jobs, "--out", whole.string()});
  ASSERT_EQ(w.status, 0) << w.err;

  // Shard 0 explicitly, shard 1 from a Slurm array (--array=1-3: task 2 is shard 1 of 3),
  // shard 2 from a Kubernetes Indexed Job.
  const Proc s0 = RunMograph({"batch", "--graph", Graph(), "--jobs", jobs, "--out", sharded.string(), "--shard", "0/3"});
  const Proc s1 = RunMograph({"batch", "--graph", Graph(), "--jobs", jobs, "--out", sharded.string()},
                             {{"SLURM_ARRAY_TASK_ID", "2"}, {"SLURM_ARRAY_TASK_MIN", "1"},
                              {"SLURM_ARRAY_TASK_COUNT", "3"}, {"SLURM_ARRAY_TASK_STEP", "1"}});
  const Proc s2 = RunMograph({"batch", "--graph", Graph(), "--jobs", jobs, "--out", sharded.string(), "--shard-count",
                              "3"},
                             {{"JOB_COMPLETION_INDEX", "2"}});
  ASSERT_EQ(s0.status, 0) << s0.err;
  ASSERT_EQ(s1.status, 0) << s1.err;
  ASSERT_EQ(s2.status, 0) << s2.err;
  EXPECT_EQ(json::parse(s0.out)["jobs"], 2);  // jobs 0 and 3
  EXPECT_EQ(json::parse(s1.out)["shard"], "1/3");
  EXPECT_EQ(json::parse(s1.out)["jobs"], 2);  // jobs 1 and 4
  EXPECT_EQ(json::parse(s2.out)["shard"], "2/3");
  EXPECT_EQ(json::parse(s2.out)["jobs"], 1);  // job 2
  EXPECT_TRUE(fs::exists(sharded / "line_000004.bvh"));  // job 3 (line 4) in shard 0
  EXPECT_TRUE(fs::exists(sharded / "log.shard-1-of-3.jsonl"));
  for (int line = 1; line <= 5; ++line) {
    const std::string name = "line_00000" + std::to_string(line) + ".bvh";
    EXPECT_EQ(SlurpFile(sharded / name), SlurpFile(whole / name)) << name;
    EXPECT_FALSE(SlurpFile(whole / name).empty()) << name;
  }
  // MOGRAPH_SHARD_COUNT instead of --shard-count.
  const Proc k = RunMograph({"batch", "--graph", Graph(), "--jobs", jobs, "--out", sharded.string()},
                            {{"JOB_COMPLETION_INDEX", "0"}, {"MOGRAPH_SHARD_COUNT", "3"}});
  EXPECT_EQ(k.status, 0) << k.err;
  EXPECT_EQ(json::parse(k.out)["skipped"], 2);
}

// Determinism across thread counts: the same jobs with --threads 1, 2 and 3 give byte-equal
// BVH files and the same reports (search time aside).
TEST_F(BatchTest, OutputsDoNotDependOnTheThreadCount) {
  std::vector<std::string> lines;
  for (int i = 0; i < 4; ++i)
    lines.push_back(R"({"path": [[0, 0], [)" + std::to_string(150 * i) + R"(, 400], [0, 700]], "deadline_ms": 60000, "seed": )" +
                    std::to_string(i) + "}");
  const std::string jobs = Jobs("threads.jsonl", lines);
  std::map<std::string, std::map<std::string, std::string>> outputs;  // threads -> file -> content
  for (const char* threads : {"1", "2", "3"}) {
    const fs::path out = Dir() / (std::string("threads_") + threads);
    const Proc r = RunMograph({"batch", "--graph", Graph(), "--jobs", jobs, "--out", out.string(), "--threads", threads});
    ASSERT_EQ(r.status, 0) << r.err;
    for (const std::string& name : Names(out)) {
      if (name.rfind("log.", 0) == 0) continue;
      std::string text = SlurpFile(out / name);
      if (name.size() > 5 && name.substr(name.size() - 5) == ".json") {
        json rep = json::parse(text);
        rep["search"].erase("seconds");
        text = rep.dump();
      }
      outputs[threads][name] = text;
    }
  }
  ASSERT_EQ(outputs["1"].size(), 8u);  // 4 jobs x (BVH + report)
  EXPECT_EQ(outputs["1"], outputs["2"]);
  EXPECT_EQ(outputs["1"], outputs["3"]);
}

TEST_F(BatchTest, FatalErrorsOneLine) {
  const std::string jobs = Jobs("one.jsonl", {R"({"path": [[0, 0], [0, 600]]})"});
  const std::string out = (Dir() / "fatal").string();
  auto expect_fail = [](const Proc& r, const std::string& fragment, int status = 1) {
    EXPECT_EQ(r.status, status) << fragment;
    EXPECT_NE(r.err.find(fragment), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  };
  expect_fail(RunMograph({"batch", "--graph", (Dir() / "none.graph").string(), "--jobs", jobs, "--out", out}),
              "none.graph");
  expect_fail(RunMograph({"batch", "--graph", Graph(), "--jobs", (Dir() / "none.jsonl").string(), "--out", out}),
              "--jobs: ");
  expect_fail(RunMograph({"batch", "--graph", Graph(), "--jobs", jobs, "--out", out, "--shard", "3/3"}),
              "--shard: expected I/N with 0 <= I < N (e.g. 0/4), got '3/3'");
  expect_fail(RunMograph({"batch", "--graph", Graph(), "--jobs", jobs, "--out", out}, {{"JOB_COMPLETION_INDEX", "1"}}),
              "JOB_COMPLETION_INDEX is set but the shard count is not");
  expect_fail(RunMograph({"batch", "--graph", Graph(), "--jobs", jobs, "--out", out},
                         {{"SLURM_ARRAY_TASK_ID", "5"}, {"SLURM_ARRAY_TASK_COUNT", "2"}}),
              "SLURM_ARRAY_TASK_ID 5 is not task");
  expect_fail(RunMograph({"batch", "--graph", Graph(), "--jobs", jobs, "--out", out, "--shard", "0/2",
                          "--shard-count", "3"}),
              "--shard-count 3 disagrees with --shard (0/2)");
  const std::string file = (Dir() / "plain.txt").string();
  WriteTextFile(file, "x");
  expect_fail(RunMograph({"batch", "--graph", Graph(), "--jobs", jobs, "--out", file + "/sub"}), "--out ");
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace mg
