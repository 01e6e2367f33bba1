// The path constraint's `satisfied` (graph/path_constraint.h) and the search's
// expansion budget as a hard bound: unit checks of the rule on hand-made
// measurements, and end to end on the generated set, where max_expansions 100
// used to report 441 expansions and a walk at progress 0.40, 990 units from the
// path's end, as `satisfied: true` with no warning about it.
#include "graph/path_constraint.h"

#include <gtest/gtest.h>

#include <memory>

#include "core/locomotion_generator.h"
#include "graph/graph_builder.h"
#include "graph/synthesis.h"

namespace mg::graph {
namespace {

PathDeviation Measured(double progress, double final_distance, double length) {
  PathDeviation pd;
  pd.progress = progress;
  pd.final_distance = final_distance;
  pd.path_length = length;
  return pd;
}

TEST(PathConstraint, SatisfiedOnlyWhenTheEndIsNearAndThePathCovered) {
  const double bl = 170;  // file units
  const double tol = kPathEndToleranceBl * bl;
  // Ends at the end point with nothing left: met.
  EXPECT_TRUE(CheckPathConstraint(Measured(1.0, 0.2 * bl, 2000), bl).satisfied);
  // Just inside both tolerances: met; just outside either: not.
  EXPECT_TRUE(CheckPathConstraint(Measured(1 - 0.99 * tol / 2000, 0.99 * tol, 2000), bl).satisfied);
  EXPECT_FALSE(CheckPathConstraint(Measured(1.0, 1.01 * tol, 2000), bl).satisfied);
  EXPECT_FALSE(CheckPathConstraint(Measured(1 - 1.01 * tol / 2000, 0, 2000), bl).satisfied);
  // A closed path (a circle): the end is next to the start, so a walk that stopped
  // at the start is near the end point but has covered nothing.
  EXPECT_FALSE(CheckPathConstraint(Measured(0.02, 0.1 * bl, 2000), bl).satisfied);
  // The case: progress 0.87, 291 units away.
  const ConstraintError ce = CheckPathConstraint(Measured(0.87, 291, 1200), bl);
  EXPECT_FALSE(ce.satisfied);
  EXPECT_EQ(ce.kind, ConstraintKind::kPath);
  EXPECT_NEAR(ce.error, 0.13, 1e-12);
  EXPECT_NE(ce.detail.find("tolerance 0.50 bl"), std::string::npos) << ce.detail;
  auto w = PathStopsShortWarning(ce, Measured(0.87, 291, 1200), bl, "the budget");
  ASSERT_TRUE(w);
  EXPECT_EQ(w->rfind("path: the walk stops short: progress 0.870, it ends 291.00 units (1.71 bl)", 0), 0u) << *w;
  EXPECT_NE(w->find("; the budget"), std::string::npos);
  EXPECT_FALSE(PathStopsShortWarning(CheckPathConstraint(Measured(1.0, 0, 2000), bl), Measured(1.0, 0, 2000), bl, ""));
}

const MotionGraph& Generated() {
  static const MotionGraphPtr g = [] {
    auto built = BuildGraph(core::GenerateLocomotionSet(), {}, BuildParams{});
    EXPECT_TRUE(built.ok()) << built.error().message;
    return built.ok() ? built->graph : nullptr;
  }();
  return *g;
}

const ConstraintError* PathOf(const SynthesisReport& rep) {
  for (const ConstraintError& c : rep.constraints)
    if (c.kind == ConstraintKind::kPath) return &c;
  return nullptr;
}

bool Warned(const SynthesisReport& rep, const std::string& needle) {
  for (const std::string& w : rep.warnings)
    if (w.find(needle) != std::string::npos) return true;
  return false;
}

// r synthesized on the generated set with max_expansions = budget, not rendered.
auto WithBudget(SynthesisRequest r, long long budget) {
  r.max_expansions = budget;
  SynthesisOptions so;
  so.render = false;
  return Synthesize(Generated(), r, so);
}

TEST(PathConstraint, ExpansionBudgetIsHardAndAShortWalkSaysSo) {
  SynthesisRequest r;
  r.path = {{0, 0}, {400, 0}, {400, 400}};
  r.deadline_ms = 60000;
  for (long long budget : {1LL, 100LL, 1000LL}) {
    SCOPED_TRACE(budget);
    auto res = WithBudget(r, budget);
    ASSERT_TRUE(res.ok()) << res.error().message;
    const SynthesisReport& rep = res->report;
    EXPECT_LE(rep.search.expanded, budget);
    EXPECT_TRUE(rep.search.budget_hit);
    EXPECT_GT(rep.search.greedy_steps, 0);  // the walk still comes back, greedily
    const ConstraintError* path = PathOf(rep);
    ASSERT_NE(path, nullptr);
    const double bl = Generated().database().skeleton->CharacteristicLength();
    const bool near = rep.final_distance <= kPathEndToleranceBl * bl &&
                      (1 - rep.progress) * 800 <= kPathEndToleranceBl * bl;
    EXPECT_EQ(path->satisfied, near) << path->detail;
    EXPECT_EQ(Warned(rep, "stops short"), !near);
    if (!near) {
      EXPECT_TRUE(Warned(rep, "max_expansions " + std::to_string(budget)));
    }
  }
  // The budget of 100 is the case: it does stop short.
  auto res = WithBudget(r, 100);
  ASSERT_TRUE(res.ok());
  EXPECT_FALSE(PathOf(res->report)->satisfied);
  // Without the budget the same path is followed to its end and met.
  auto full = WithBudget(r, 2'000'000);
  ASSERT_TRUE(full.ok());
  EXPECT_TRUE(PathOf(full->report)->satisfied) << PathOf(full->report)->detail;
  EXPECT_FALSE(Warned(full->report, "stops short"));
  EXPECT_FALSE(full->report.search.budget_hit);
}

// A long path's rounds each get a share of max_expansions (twice the even
// share over the rounds still to come); when they stop at it before the whole
// budget is used, the warning says so instead of "budget reached" (a 1000 m
// path on cmu/ said "expansion budget of 2000000 reached" after 23,035).
TEST(PathConstraint, RoundsHeldToTheirShareAreNotReportedAsASpentBudget) {
  SynthesisRequest r;
  r.path = {{0, 0}, {20000, 0}};
  r.deadline_ms = 60000;
  int shares = 0;
  for (long long budget : {3000LL, 20000LL}) {
    SCOPED_TRACE(budget);
    auto res = WithBudget(r, budget);
    ASSERT_TRUE(res.ok()) << res.error().message;
    const SynthesisReport& rep = res->report;
    ASSERT_TRUE(rep.search.budget_hit);
    const bool spent = rep.search.expanded >= budget;
    shares += !spent;
    EXPECT_EQ(Warned(rep, "expansion budget of " + std::to_string(budget) + " reached"), spent);
    EXPECT_EQ(Warned(rep, "share of the expansion budget (max_expansions " + std::to_string(budget)), !spent);
  }
  EXPECT_GT(shares, 0) << "no budget left part of itself unused: the case is not tested";
}

}  // namespace
}  // namespace mg::graph
