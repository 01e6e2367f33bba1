// Peak memory of parsing a JSON body is bounded by the body (issue 12: "every
// parser's peak memory is at most 4 x the body"): worst-case bodies (many tiny
// values, empty containers, many keys, a long path of short numbers, one huge
// string) are either refused before the tree is built or parsed within
// 4 x the body + the 1 MiB allowance. Memory is measured, not estimated: this
// file replaces the global operator new / delete of the test program with
// counting versions (current and peak bytes, malloc_usable_size of each block).
#include <gtest/gtest.h>
#include <malloc.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <string>

#include "api/json_fields.h"
#include "api/synthesize_request_json.h"

namespace {
std::atomic<long long> g_current{0}, g_peak{0};

void* Counted(size_t n) {
  void* p = std::malloc(n ? n : 1);
  if (!p) throw std::bad_alloc();
  const long long now = g_current.fetch_add(static_cast<long long>(malloc_usable_size(p))) +
                        static_cast<long long>(malloc_usable_size(p));
  long long peak = g_peak.load();
  while (now > peak && !g_peak.compare_exchange_weak(peak, now)) {
  }
  return p;
}
void Uncounted(void* p) {
  if (!p) return;
  g_current.fetch_sub(static_cast<long long>(malloc_usable_size(p)));
  std::free(p);
}
}  // namespace

void* operator new(size_t n) { return Counted(n); }
void* operator new[](size_t n) { return Counted(n); }
void operator delete(void* p) noexcept { Uncounted(p); }
void operator delete[](void* p) noexcept { Uncounted(p); }
void operator delete(void* p, size_t) noexcept { Uncounted(p); }
void operator delete[](void* p, size_t) noexcept { Uncounted(p); }
// The nothrow forms too (std::stable_sort's temporary buffer takes one and gives it
// back through the sized delete above): every block this program frees is one of
// ours (ASan: alloc-dealloc-mismatch otherwise).
void* operator new(size_t n, const std::nothrow_t&) noexcept {
  try {
    return Counted(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](size_t n, const std::nothrow_t&) noexcept {
  try {
    return Counted(n);
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p, const std::nothrow_t&) noexcept { Uncounted(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { Uncounted(p); }

namespace mg::api {
namespace {

// Bytes allocated at the peak of fn() above what was allocated before it
// (whatever fn returns is still alive at the end, so it counts).
template <typename F>
long long PeakOf(F&& fn) {
  const long long before = g_current.load();
  g_peak.store(before);
  fn();
  return g_peak.load() - before;
}

struct Case {
  std::string name;
  std::string body;
};

std::string Repeat(const std::string& item, size_t n, const std::string& open, const std::string& close) {
  std::string s = open;
  s.reserve(open.size() + n * (item.size() + 1) + close.size());
  for (size_t i = 0; i < n; ++i) {
    if (i) s += ',';
    s += item;
  }
  return s + close;
}

constexpr double kRatio = 4;
constexpr long long kAllowance = 1 << 20;

TEST(JsonMemoryTest, WorstCaseBodiesAreRefusedOrParsedWithinFourTimesTheirSize) {
  std::vector<Case> cases = {
      {"a million zeros", Repeat("0", 1'000'000, "[", "]")},
      {"empty arrays", Repeat("[]", 600'000, "[", "]")},
      {"empty objects", Repeat("{}", 600'000, "[", "]")},
      {"empty strings", Repeat("\"\"", 600'000, "[", "]")},
      {"nulls in nested arrays", Repeat("[null,[0]]", 150'000, "[", "]")},
      {"20-char strings", Repeat("\"abcdefghijklmnopqrst\"", 80'000, "[", "]")},
      {"one huge string", "{\"name\":\"" + std::string(3'000'000, 'x') + "\"}"},
  };
  {
    std::string many_keys = "{";
    for (int i = 0; i < 200'000; ++i) many_keys += (i ? ",\"k" : "\"k") + std::to_string(i) + "\":0";
    cases.push_back({"200000 keys", many_keys + "}"});
  }
  int refused = 0;
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    bool ok = false;
    std::string error;
    const long long peak = PeakOf([&] {
      auto parsed = ParseJson(c.body);
      ok = parsed.ok();
      if (!ok) error = parsed.error().message;
    });
    const long long bound = static_cast<long long>(kRatio * static_cast<double>(c.body.size())) + kAllowance;
    EXPECT_LE(peak, bound) << (ok ? "parsed" : "refused: " + error) << ", body " << c.body.size() << " bytes";
    if (!ok) {
      ++refused;
      EXPECT_NE(error.find("in memory, more than 4 x"), std::string::npos) << error;
    }
    std::printf("[ measured ] %-24s body %8zu B, peak %9lld B (%.2f x), %s\n", c.name.c_str(), c.body.size(), peak,
                static_cast<double>(peak) / static_cast<double>(c.body.size()), ok ? "parsed" : "refused");
  }
  // The many-small-values cases cannot fit: the estimate refuses them.
  EXPECT_GE(refused, 7);
}

// The estimate is an upper bound of what the parse really allocates: the check
// refuses before spending, so it must not underestimate.
TEST(JsonMemoryTest, TreeEstimateIsAnUpperBound) {
  const std::vector<std::string> bodies = {
      Repeat("0", 20'000, "[", "]"),
      Repeat("[1.5,-2]", 20'000, "[", "]"),
      Repeat("{\"a\":[],\"bbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbb\":\"ccccccccccccccccccccccc\"}", 5'000, "[", "]"),
      "{\"poses\":[{\"bvh\":\"" + std::string(200'000, 'h') + "\",\"time_s\":1}],\"seed\":3}",
      Repeat("{\"k\":{\"k\":{\"k\":[null,true,false]}}}", 5'000, "[", "]"),
  };
  JsonShapeLimits unbounded;
  unbounded.max_tree_ratio = 1e9;
  for (const std::string& b : bodies) {
    const size_t estimate = JsonTreeBytes(b);
    const long long peak = PeakOf([&] { ASSERT_TRUE(ParseJson(b, "body", unbounded).ok()); });
    EXPECT_GE(static_cast<long long>(estimate), peak) << b.substr(0, 60);
    EXPECT_LE(static_cast<long long>(estimate), 3 * peak + 4096) << "estimate far too pessimistic: " << b.substr(0, 60);
  }
}

// A long path of short numbers is the largest legitimate body: as a tree it would
// take about 11 x its text; read from the text it stays within the bound, and
// gives the same points as the tree reader (the reference).
TEST(JsonMemoryTest, LongPathIsReadFromTheTextWithinTheBound) {
  std::string body = "{\"deadline_ms\":500,\"path\":[";
  for (int i = 0; i < 100'000; ++i) body += (i ? ",[" : "[") + std::to_string(i % 10) + "," + std::to_string(i % 7) + "]";
  body += "],\"seed\":1}";
  SynthesizeLimits limits;
  bool ok = false;
  std::string error;
  size_t points = 0;
  const long long peak = PeakOf([&] {
    auto call = ParseSynthesizeRequest(body, limits);
    ok = call.ok();
    if (ok) points = call->request.path.size();
    if (!ok) error = call.error().message;
  });
  ASSERT_TRUE(ok) << error;
  EXPECT_EQ(points, 100'000u);
  EXPECT_LE(peak, static_cast<long long>(kRatio * static_cast<double>(body.size())) + kAllowance)
      << "body " << body.size() << " bytes";
  std::printf("[ measured ] path of 100000 points: body %zu B, peak %lld B (%.2f x)\n", body.size(), peak,
              static_cast<double>(peak) / static_cast<double>(body.size()));
  // As a tree the same body is refused by the estimate.
  EXPECT_FALSE(ParseJson(body).ok());

  // Same points as the tree reader on bodies the tree can hold.
  for (const std::string& small : {std::string(R"({"path":[[0,0],[1e3,-2.5],[ 3 , 4 ]]})"),
                                  std::string(R"({"seed":2,"path":[],"start":{"clip":"a","frame":0}})"),
                                  std::string(R"({"path":[[1,2],[3,4]],"start_position":[1,2]})")}) {
    SCOPED_TRACE(small);
    auto fast = ParseSynthesizeRequest(small, limits);
    auto tree = ParseJson(small);
    ASSERT_TRUE(tree.ok());
    auto reference = SynthesizeCallFromJson(*tree, limits);
    ASSERT_EQ(fast.ok(), reference.ok());
    if (fast.ok()) {
      EXPECT_EQ(fast->request.path, reference->request.path);
    }
  }
}

TEST(JsonMemoryTest, PathsOfAnotherShapeGetTheTreeReadersMessages) {
  SynthesizeLimits limits;
  limits.max_path_points = 3;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {R"({"path":[[0,0],[1,"a"]]})", "path[1][1]: expected number, got string"},
      {R"({"path":[[0,0],[1,2,3]]})", "path[1]: expected [x, z] (2 numbers), got 3 values"},
      {R"({"path":[[0,0],[[1],2]]})", "path[1][0]: expected number, got array"},
      {R"({"path":5})", "path: expected array of [x, z] points, got number"},
      {R"({"path":[[0,0],[1,1]],"path":[[2,2]]})", "duplicate field 'path'"},
      {R"({"path":[[0,0],[1,1],[2,2],[3,3]]})", "path: expected at most 3 points, got 4"},
      {R"({"path":[[0,0],[1e400,1]]})", "numbers must be finite"},
      {R"({"path":[[0,0],[1,1]],"paht":1})", "paht: unknown field"},
      {R"({"path":[[0,0],[1,1]})", "malformed JSON"},
  };
  for (const auto& [body, want] : cases) {
    SCOPED_TRACE(body);
    auto call = ParseSynthesizeRequest(body, limits);
    ASSERT_FALSE(call.ok());
    EXPECT_NE(call.error().message.find(want), std::string::npos) << call.error().message;
  }
}

TEST(JsonMemoryTest, TopLevelFieldText) {
  const auto text_of = [](std::string_view doc, std::string_view key) -> std::string {
    const auto span = TopLevelFieldText(doc, key);
    return span ? std::string(doc.substr(span->first, span->second - span->first)) : "(none)";
  };
  EXPECT_EQ(text_of(R"({"path":[[0,0],[1,2]]})", "path"), "[[0,0],[1,2]]");
  EXPECT_EQ(text_of(R"( { "a" : "path" , "path" : [ 1 ] } )", "path"), "[ 1 ]");
  EXPECT_EQ(text_of(R"({"start":{"path":[1]},"path":[2]})", "path"), "[2]");
  EXPECT_EQ(text_of(R"({"s":"x\"path\":[9]","path":7})", "path"), "7");
  EXPECT_EQ(text_of(R"({"start":{"path":[1]}})", "path"), "(none)");
  EXPECT_EQ(text_of(R"([{"path":[1]}])", "path"), "(none)");
  EXPECT_EQ(text_of(R"({"path")", "path"), "(none)");
}

}  // namespace
}  // namespace mg::api
