// The quality targets table of docs/quality.md ("Targets enforced in CI"), read by
// tests/quality/quality_targets_test.cc so that the document and the test cannot drift.
//
// The table follows the marker line `<!-- quality-targets -->`; each row is
//   | `key` | what it measures | target | today | enforced |
// target:   "<= X" or ">= X" (the goal, e.g. issue 11's "<= 0.05");
// today:    the figure measured when the row was last updated (informational);
// enforced: "target" (the target is met today, so it is what the test enforces), or a
//           number in the target's direction: the level the test fails beyond while the
//           target is not yet met (today's figure plus a stated margin). A figure that
//           meets the target passes whatever the enforced level, so an improvement never
//           fails the test.
#pragma once

#include <cmath>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

namespace mg::test {

struct QualityTarget {
  std::string key;      // e.g. "suite.dev_mean_bl"
  std::string what;
  bool at_most = true;  // "<=" (else ">=")
  double target = 0;
  double today = 0;
  double enforced = 0;  // == target when the target is met today
  int line = 0;         // 1-based line in the document
};

// What one measured figure is against its row.
enum class TargetVerdict { kMet, kNotYetMet, kFailed };

inline TargetVerdict Judge(const QualityTarget& t, double measured) {
  auto within = [&](double limit) { return t.at_most ? measured <= limit : measured >= limit; };
  if (std::isnan(measured)) return TargetVerdict::kFailed;
  if (within(t.target)) return TargetVerdict::kMet;
  if (within(t.enforced)) return TargetVerdict::kNotYetMet;
  return TargetVerdict::kFailed;
}

namespace quality_targets_detail {

inline std::string Trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t`*");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t`*");
  return s.substr(a, b - a + 1);
}

inline std::optional<double> Number(const std::string& s) {
  const std::string t = Trim(s);
  if (t.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (end != t.c_str() + t.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

inline std::vector<std::string> Cells(const std::string& row) {
  std::vector<std::string> cells;
  size_t i = row.find('|');
  while (i != std::string::npos) {
    const size_t j = row.find('|', i + 1);
    if (j == std::string::npos) break;
    cells.push_back(Trim(row.substr(i + 1, j - i - 1)));
    i = j;
  }
  return cells;
}

}  // namespace quality_targets_detail

// Parses the table after the marker in `markdown`. On a malformed table returns an
// empty list and sets *error to what and where (line number, cell).
inline std::vector<QualityTarget> ParseQualityTargets(const std::string& markdown, std::string* error) {
  using namespace quality_targets_detail;
  std::vector<QualityTarget> out;
  std::vector<std::string> lines;
  for (size_t a = 0; a <= markdown.size();) {
    size_t b = markdown.find('\n', a);
    if (b == std::string::npos) b = markdown.size();
    lines.push_back(markdown.substr(a, b - a));
    a = b + 1;
  }
  size_t i = 0;
  while (i < lines.size() && lines[i].find("<!-- quality-targets -->") == std::string::npos) ++i;
  if (i == lines.size()) {
    *error = "no `<!-- quality-targets -->` marker";
    return {};
  }
  ++i;
  while (i < lines.size() && Trim(lines[i]).empty()) ++i;
  int row = 0;
  for (; i < lines.size() && !lines[i].empty() && lines[i][0] == '|'; ++i, ++row) {
    if (row < 2) continue;  // header and separator
    const std::vector<std::string> c = Cells(lines[i]);
    const std::string where = "line " + std::to_string(i + 1) + ": ";
    if (c.size() != 5) {
      *error = where + "expected 5 cells (key, what, target, today, enforced), got " + std::to_string(c.size());
      return {};
    }
    QualityTarget t;
    t.key = c[0];
    t.what = c[1];
    t.line = static_cast<int>(i + 1);
    const std::string& target = c[2];
    if (target.rfind("<=", 0) == 0) t.at_most = true;
    else if (target.rfind(">=", 0) == 0) t.at_most = false;
    else {
      *error = where + "target: expected \"<= X\" or \">= X\", got \"" + target + "\"";
      return {};
    }
    const std::optional<double> tv = Number(target.substr(2)), today = Number(c[3]);
    if (!tv || !today) {
      *error = where + (tv ? "today: expected a number, got \"" + c[3] + "\"" : "target: no number in \"" + target + "\"");
      return {};
    }
    t.target = *tv;
    t.today = *today;
    if (c[4] == "target") t.enforced = t.target;
    else if (const std::optional<double> e = Number(c[4])) t.enforced = *e;
    else {
      *error = where + "enforced: expected \"target\" or a number, got \"" + c[4] + "\"";
      return {};
    }
    // The enforced level is the target or looser, never stricter.
    if (t.at_most ? t.enforced < t.target : t.enforced > t.target) {
      *error = where + "enforced " + c[4] + " is stricter than the target " + target;
      return {};
    }
    for (const QualityTarget& o : out)
      if (o.key == t.key) {
        *error = where + "key " + t.key + " repeats line " + std::to_string(o.line);
        return {};
      }
    out.push_back(t);
  }
  if (out.empty()) *error = "no rows in the table after the marker";
  return out;
}

}  // namespace mg::test
