// The quality targets of docs/quality.md, enforced on the real data (issue 15): the cmu/
// clips are built by the real build (`mograph build --bvh cmu/ --out G` with default
// params, the binary a user runs), the saved graph is loaded, and every named path and
// the 40 paths of the random suite (tests/path_suite.h, the ones synth_quality_bench
// measures) are synthesized with the default request (deadline 60 s, so the walks do not
// depend on the machine's load). Their figures are checked against the table in
// docs/quality.md "Targets enforced in CI", read from the document itself
// (quality_targets.h): a figure that meets its target passes; one that does not yet
// meet it passes while it stays within the row's enforced level (today's figure plus
// the stated margin) and is printed as "not yet met"; beyond that level the test fails.
// Foot skate and acceleration are measured on the synthesized walks, against the
// graph's own source clips (graph/motion_quality.h, as the bench does).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "graph/graph_file.h"
#include "graph/motion_quality.h"
#include "graph/synthesis.h"
#include "path_suite.h"
#include "quality/quality_targets.h"
#include "test_data.h"
#include "tools/cli_process.h"

namespace mg::test {
namespace {

using Eigen::Vector2d;

// Metres to cmu/ file units: the CMU factor of the data README (the bench's default),
// so the paths are the documented ones.
constexpr double kCmuUnitsPerMetre = 17.73;
constexpr uint64_t kSuiteSeed = 11;

std::string QualityDoc() { return SlurpFile(std::filesystem::path(MOGRAPH_SOURCE_DIR) / "docs" / "quality.md"); }

// ---- The table parser ---------------------------------------------------------

const char* kHeader = "<!-- quality-targets -->\n| key | what | target | today | enforced |\n|---|---|---|---|---|\n";

TEST(QualityTargetsTable, ReadsRows) {
  std::string err;
  const auto t = ParseQualityTargets(std::string("intro\n") + kHeader +
                                         "| `a.x` | mean | <= 0.05 | 0.06 | 0.066 |\n"
                                         "| `a.y` | progress | >= 0.98 | 0.99 | target |\n\nafter | not a row |\n",
                                     &err);
  ASSERT_EQ(t.size(), 2u) << err;
  EXPECT_EQ(t[0].key, "a.x");
  EXPECT_TRUE(t[0].at_most);
  EXPECT_DOUBLE_EQ(t[0].target, 0.05);
  EXPECT_DOUBLE_EQ(t[0].today, 0.06);
  EXPECT_DOUBLE_EQ(t[0].enforced, 0.066);
  EXPECT_EQ(t[0].line, 5);  // intro, marker, header, separator
  EXPECT_FALSE(t[1].at_most);
  EXPECT_DOUBLE_EQ(t[1].enforced, 0.98);
}

TEST(QualityTargetsTable, RefusesMalformedRowsSayingWhere) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"| `a` | m | < 0.05 | 0.06 | target |\n", "line 4: target"},
      {"| `a` | m | <= x | 0.06 | target |\n", "line 4: target: no number"},
      {"| `a` | m | <= 0.05 | - | target |\n", "line 4: today"},
      {"| `a` | m | <= 0.05 | 0.06 | soon |\n", "line 4: enforced"},
      {"| `a` | m | <= 0.05 | 0.06 | 0.04 |\n", "stricter than the target"},
      {"| `a` | m | >= 0.98 | 0.9 | 0.99 |\n", "stricter than the target"},
      {"| `a` | m | <= 0.05 | 0.06 |\n", "expected 5 cells"},
      {"| `a` | m | <= 0.05 | 0.06 | target |\n| `a` | m | <= 0.05 | 0.06 | target |\n", "repeats line 4"},
      {"", "no rows"},
  };
  for (const auto& [rows, what] : bad) {
    std::string err;
    EXPECT_TRUE(ParseQualityTargets(kHeader + rows, &err).empty()) << rows;
    EXPECT_NE(err.find(what), std::string::npos) << rows << " -> " << err;
  }
  std::string err;
  EXPECT_TRUE(ParseQualityTargets("| `a` | m | <= 0.05 | 0.06 | target |\n", &err).empty());
  EXPECT_NE(err.find("marker"), std::string::npos) << err;
}

TEST(QualityTargetsTable, AnImprovementNeverFails) {
  QualityTarget at_most{"k", "", true, 0.05, 0.06, 0.066, 1};
  EXPECT_EQ(Judge(at_most, 0.01), TargetVerdict::kMet);
  EXPECT_EQ(Judge(at_most, 0.05), TargetVerdict::kMet);
  EXPECT_EQ(Judge(at_most, 0.06), TargetVerdict::kNotYetMet);
  EXPECT_EQ(Judge(at_most, 0.066), TargetVerdict::kNotYetMet);
  EXPECT_EQ(Judge(at_most, 0.0661), TargetVerdict::kFailed);
  EXPECT_EQ(Judge(at_most, std::nan("")), TargetVerdict::kFailed);
  QualityTarget at_least{"k", "", false, 0.98, 0.88, 0.86, 1};
  EXPECT_EQ(Judge(at_least, 1.0), TargetVerdict::kMet);
  EXPECT_EQ(Judge(at_least, 0.87), TargetVerdict::kNotYetMet);
  EXPECT_EQ(Judge(at_least, 0.85), TargetVerdict::kFailed);
}

// The document's own table parses, and names only figures this test measures (checked
// again, against the measured figures, by the real-data test below).
TEST(QualityTargetsTable, DocumentTableParses) {
  std::string err;
  const auto t = ParseQualityTargets(QualityDoc(), &err);
  EXPECT_FALSE(t.empty()) << "docs/quality.md: " << err;
}

// ---- The real-data check --------------------------------------------------------

struct Walk {
  std::string name, kind;  // kind: "named" or the suite kind
  bool ok = false;
  std::string error;
  bool deadline_hit = false;
  int frames = 0;
  double seconds = 0, wall_s = 0;
  double mean_bl = 0, max_bl = 0, progress = 0, final_bl = 0, skate = 0, accel = 0;
};

Walk SynthesizeOne(const graph::MotionGraph& g, const std::string& name, const std::string& kind,
                   const std::vector<Vector2d>& path) {
  Walk w;
  w.name = name;
  w.kind = kind;
  graph::SynthesisRequest req;  // the defaults, but a deadline no search reaches
  req.path = path;
  req.deadline_ms = 60000;
  const auto t0 = std::chrono::steady_clock::now();
  auto res = graph::Synthesize(g, req, graph::SynthesisOptions{});
  w.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!res.ok()) {
    w.error = res.error().message;
    return w;
  }
  w.ok = true;
  w.deadline_hit = res->report.search.deadline_hit;
  w.frames = res->motion.num_frames();
  w.seconds = res->motion.duration();
  const graph::MotionQuality q = graph::MeasureQuality(res->motion, g.database().travel, path);
  w.mean_bl = q.path.mean_bl;
  w.max_bl = q.path.max_bl;
  w.progress = q.path.progress;
  w.final_bl = q.path.final_distance / q.body_length;
  w.skate = q.skate.mean;
  w.accel = q.acceleration.max;
  return w;
}

// Linear interpolation between order statistics (as synth_quality_bench's summary).
double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double x = q * (v.size() - 1);
  const size_t i = static_cast<size_t>(x), j = std::min(v.size() - 1, i + 1);
  return v[i] + (x - i) * (v[j] - v[i]);
}

TEST(QualityTargets, CmuDefaultBuildMeetsTheDocumentedTargets) {
  std::string err;
  const std::vector<QualityTarget> targets = ParseQualityTargets(QualityDoc(), &err);
  ASSERT_FALSE(targets.empty()) << "docs/quality.md: " << err;
  if (BvhFiles("cmu").empty()) MOGRAPH_DATA_MISSING() << "no cmu/*.bvh in " << DataDir();

  // The real build, as a user runs it.
  const auto t0 = std::chrono::steady_clock::now();
  const std::filesystem::path graph_file = TempDir() / "cmu.graph";
  const Proc built = RunMograph({"build", "--bvh", (DataDir() / "cmu").string(), "--out", graph_file.string()});
  ASSERT_EQ(built.status, 0) << built.err;
  auto loaded = graph::LoadGraph(graph_file);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  const graph::MotionGraph& g = *loaded->graph;
  const double build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  // The sources' figures: every database clip, at the graph's working rate.
  std::vector<const core::Motion*> sources;
  for (const core::Motion& c : g.database().clips) sources.push_back(&c);
  const double src_skate = graph::MeasureFootSkate(sources).mean;
  const double src_accel = graph::MeasureJointAcceleration(sources).max;
  ASSERT_GT(src_skate, 0);
  ASSERT_GT(src_accel, 0);

  struct Job {
    std::string name, kind;
    std::vector<Vector2d> path;
  };
  std::vector<Job> jobs;
  for (const bench::NamedPath& p : bench::NamedPaths(kCmuUnitsPerMetre)) jobs.push_back({p.name, "named", p.points});
  const std::vector<bench::SuitePath> suite = bench::Suite(kCmuUnitsPerMetre, kSuiteSeed);
  ASSERT_EQ(suite.size(), 40u);
  for (size_t i = 0; i < suite.size(); ++i)
    jobs.push_back({"suite " + std::to_string(i) + ": " + suite[i].what, suite[i].kind, suite[i].points});

  // The graph is shared read-only; the walks do not depend on which thread runs them.
  std::vector<Walk> walks(jobs.size());
  std::atomic<size_t> next{0};
  const auto t1 = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  const unsigned threads = std::clamp(std::thread::hardware_concurrency(), 1u, 4u);
  for (unsigned k = 0; k < threads; ++k)
    pool.emplace_back([&] {
      for (size_t i; (i = next++) < jobs.size();) walks[i] = SynthesizeOne(g, jobs[i].name, jobs[i].kind, jobs[i].path);
    });
  for (std::thread& t : pool) t.join();
  const double synth_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();

  std::printf("cmu/ default build (mograph build) + load: %.1f s; %zu syntheses on %u threads: %.1f s\n", build_s,
              walks.size(), threads, synth_s);
  std::printf("sources: foot skate mean %.2f u/s, largest acceleration %.0f u/s^2\n", src_skate, src_accel);
  std::printf("| walk | frames | mean dev bl | max dev bl | progress | final dist bl | skate u/s | max accel u/s^2 |\n");
  std::vector<double> s_mean, s_progress, s_final, s_skate, s_accel, n_mean, n_progress, n_final, n_skate, n_accel;
  double deadline_hits = 0;
  for (const Walk& w : walks) {
    ASSERT_TRUE(w.ok) << w.name << ": " << w.error;
    std::printf("| %s | %d | %.3f | %.3f | %.3f | %.3f | %.2f | %.0f |%s\n", w.name.c_str(), w.frames, w.mean_bl, w.max_bl,
                w.progress, w.final_bl, w.skate, w.accel, w.deadline_hit ? " deadline hit" : "");
    deadline_hits += w.deadline_hit;
    const bool named = w.kind == "named";
    (named ? n_mean : s_mean).push_back(w.mean_bl);
    (named ? n_progress : s_progress).push_back(w.progress);
    (named ? n_final : s_final).push_back(w.final_bl);
    (named ? n_skate : s_skate).push_back(w.skate);
    (named ? n_accel : s_accel).push_back(w.accel);
  }
  auto mean = [](const std::vector<double>& v) {
    double t = 0;
    for (double x : v) t += x;
    return t / v.size();
  };
  // Every key of the table, measured. Per-path figures over a set are its worst path.
  const std::map<std::string, double> measured = {
      {"named.mean_dev_bl", Quantile(n_mean, 1.0)},
      {"named.progress_min", Quantile(n_progress, 0.0)},
      {"named.final_dist_bl", Quantile(n_final, 1.0)},
      {"named.skate_ratio", Quantile(n_skate, 1.0) / src_skate},
      {"named.accel_ratio", Quantile(n_accel, 1.0) / src_accel},
      {"suite.dev_mean_bl", mean(s_mean)},
      {"suite.dev_p90_bl", Quantile(s_mean, 0.9)},
      {"suite.dev_max_bl", Quantile(s_mean, 1.0)},
      {"suite.progress_min", Quantile(s_progress, 0.0)},
      {"suite.final_dist_bl", Quantile(s_final, 1.0)},
      {"suite.skate_ratio", Quantile(s_skate, 1.0) / src_skate},
      {"suite.accel_ratio", Quantile(s_accel, 1.0) / src_accel},
      {"all.deadline_hits", deadline_hits},
  };

  std::printf("\n| key | measured | target | today (doc) | enforced | verdict |\n");
  int not_met = 0;
  for (const QualityTarget& t : targets) {
    const auto it = measured.find(t.key);
    if (it == measured.end()) {
      ADD_FAILURE() << "docs/quality.md line " << t.line << ": key " << t.key << " is not measured by this test";
      continue;
    }
    const double v = it->second;
    const TargetVerdict verdict = Judge(t, v);
    const char* op = t.at_most ? "<=" : ">=";
    std::printf("| %s | %.4f | %s %.4g | %.4g | %.4g | %s |\n", t.key.c_str(), v, op, t.target, t.today, t.enforced,
                verdict == TargetVerdict::kMet         ? "met"
                : verdict == TargetVerdict::kNotYetMet ? "TARGET NOT YET MET (within the enforced level)"
                                                       : "FAILED");
    not_met += verdict == TargetVerdict::kNotYetMet;
    EXPECT_NE(verdict, TargetVerdict::kFailed)
        << t.key << " (" << t.what << ") = " << v << ", beyond the enforced level " << op << " " << t.enforced
        << " (target " << op << " " << t.target << ", docs/quality.md line " << t.line << ")";
    if (verdict == TargetVerdict::kMet && t.enforced != t.target)
      std::printf("  note: %s now meets its target: its enforced level in docs/quality.md can become \"target\"\n",
                  t.key.c_str());
  }
  for (const auto& [key, v] : measured) {
    const bool listed = std::any_of(targets.begin(), targets.end(), [&](const QualityTarget& t) { return t.key == key; });
    EXPECT_TRUE(listed) << "measured " << key << " = " << v << " has no row in docs/quality.md's targets table";
  }
  std::printf("\n%d of %zu targets not yet met (enforced at today's level; see docs/quality.md)\n", not_met,
              targets.size());
}

}  // namespace
}  // namespace mg::test
