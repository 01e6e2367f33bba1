// The `mograph` command line as a user runs it: real processes of the built
// binary (path from CMake, MOGRAPH_EXE), exit statuses, stdout / stderr and the
// files they write. synth on a graph built here from the generated set; each bad
// input of synth gets a non-zero exit and a one-line message naming the file and
// field; info, convert, generate and build --json briefly (a success and a
// failure each).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <vector>

#include "api/openapi.h"
#include "core/bvh_reader.h"
#include "core/relayout.h"
#include "core/travel.h"
#include "test_data.h"
#include "tools/cli_attribute.h"

namespace mg {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct Proc {
  int status = -1;  // exit status
  std::string out, err;
};

// Single-quoted for /bin/sh.
std::string Quote(const std::string& s) {
  std::string q(1, '\'');
  for (char c : s) {
    if (c == '\'') q.append("'\\''");
    else q.push_back(c);
  }
  q.push_back('\'');
  return q;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void Write(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

// Runs `mograph <args>` with stdout and stderr captured.
Proc Mograph(const std::vector<std::string>& args) {
  static int n = 0;
  const fs::path dir = test::TempDir();
  const fs::path out = dir / ("run" + std::to_string(n) + ".out"), err = dir / ("run" + std::to_string(n) + ".err");
  ++n;
  std::string cmd = Quote(MOGRAPH_EXE);
  for (const std::string& a : args) {
    cmd.push_back(' ');
    cmd.append(Quote(a));
  }
  cmd.append(" >").append(Quote(out.string())).append(" 2>").append(Quote(err.string())).append(" </dev/null");
  const int raw = std::system(cmd.c_str());
  Proc r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = Slurp(out);
  r.err = Slurp(err);
  return r;
}

// A failed run: non-zero exit, exactly one line on stderr, containing `fragment`.
void ExpectFailure(const Proc& r, const std::string& fragment, const std::string& what) {
  EXPECT_NE(r.status, 0) << what;
  EXPECT_NE(r.err.find(fragment), std::string::npos) << what << ": stderr was: " << r.err;
  EXPECT_EQ(r.err.rfind("mograph: error: ", 0), 0u) << what << ": " << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << what << ": " << r.err;
}

// Files left in a folder (temp files of an atomic write must not survive).
std::vector<std::string> Listing(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// The generated set written and built into a graph once per process.
class CliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(test::TempDir() / "cli");
    fs::create_directories(*dir_ / "gen");
    const Proc gen = Mograph({"generate", "--out", (*dir_ / "gen").string()});
    ASSERT_EQ(gen.status, 0) << gen.err;
    const Proc build = Mograph({"build", "--bvh", (*dir_ / "gen").string(), "--out", Graph(), "--json"});
    ASSERT_EQ(build.status, 0) << build.err;
    build_json_ = new json(json::parse(build.out));
  }
  static void TearDownTestSuite() {
    delete dir_;
    delete build_json_;
    dir_ = nullptr;
    build_json_ = nullptr;
  }
  static fs::path Dir() { return *dir_; }
  static std::string Graph() { return (*dir_ / "gen.graph").string(); }
  static std::string File(const std::string& name, const std::string& text) {
    const fs::path p = *dir_ / name;
    Write(p, text);
    return p.string();
  }
  // A 6 m straight line along +Z in the generated set's centimetres.
  static std::string StraightPath() { return File("straight.json", "[[0, 0], [0, 600]]"); }
  static fs::path* dir_;
  static json* build_json_;
};
fs::path* CliTest::dir_ = nullptr;
json* CliTest::build_json_ = nullptr;

TEST_F(CliTest, BuildJsonAndInfo) {
  const json& b = *build_json_;
  EXPECT_EQ(b["graph_file"], Graph());
  EXPECT_GT(b["nodes"].get<int>(), 0);
  EXPECT_GT(b["transitions"].get<int>(), 0);
  EXPECT_EQ(b["clips_in"].get<int>(), static_cast<int>(Listing(Dir() / "gen").size()));
  // The API's names (graph "stats" and "params", OpenAPI BuildReport / BuildParams):
  // the report's keys plus params, graph_file; params with the stored min_clip_frames.
  const json& schemas = api::OpenApiDocument()["components"]["schemas"];
  std::set<std::string> keys, expected = {"params", "graph_file"};
  for (const auto& [key, value] : b.items()) keys.insert(key);
  for (const auto& [key, value] : schemas["BuildReport"]["properties"].items()) expected.insert(key);
  EXPECT_EQ(keys, expected);
  std::set<std::string> param_keys, expected_params;
  for (const auto& [key, value] : b["params"].items()) param_keys.insert(key);
  for (const auto& [key, value] : schemas["BuildParams"]["properties"].items()) expected_params.insert(key);
  EXPECT_EQ(param_keys, expected_params);
  EXPECT_EQ(b["params"]["min_clip_frames"], 0);
  EXPECT_TRUE(b["frames_kept"].is_number() && b["threshold"].is_number() && b["total_seconds"].is_number() &&
              b["mode_used"].is_string() && b["num_joints"].is_number())
      << b.dump();
  EXPECT_EQ(b["stages"].back()["stage"], "save");
  // The body facts the build read from the frames are reported, and the --up it was given.
  EXPECT_TRUE(b.contains("units_per_metre") && b["units_per_metre"].is_number()) << b.dump();
  EXPECT_TRUE(b.contains("up_axis") && b["up_axis"].is_string()) << b.dump();
  EXPECT_EQ(b["params"]["up_axis"], "auto");

  const Proc info = Mograph({"info", Graph(), "--json"});
  ASSERT_EQ(info.status, 0) << info.err;
  const json i = json::parse(info.out);
  EXPECT_EQ(i["nodes"], b["nodes"]);
  EXPECT_EQ(i["loaded"]["nodes"], b["nodes"]);
  EXPECT_EQ(i["params"], b["params"]);
  EXPECT_EQ(i["local_minima"], b["local_minima"]);

  const std::string bvh = (Dir() / "gen" / Listing(Dir() / "gen").front()).string();
  const Proc clip = Mograph({"info", bvh});
  EXPECT_EQ(clip.status, 0) << clip.err;
  EXPECT_NE(clip.out.find("frames"), std::string::npos) << clip.out;

  ExpectFailure(Mograph({"info", (Dir() / "missing.bvh").string()}), "missing.bvh", "info of a missing file");
  ExpectFailure(Mograph({"build", "--bvh", (Dir() / "gen").string(), "--out", (Dir() / "x.graph").string(),
                         "--threshold", "abc"}),
                "--threshold", "build with a bad threshold");
  EXPECT_FALSE(fs::exists(Dir() / "x.graph"));
  ExpectFailure(Mograph({"build", "--bvh", (Dir() / "gen").string(), "--out", (Dir() / "x.graph").string(),
                         "--threshold", "4"}),
                "--threshold: 4 is relative to the body length (bl)", "build with a threshold meant in file units");
  EXPECT_FALSE(fs::exists(Dir() / "x.graph"));
  ExpectFailure(Mograph({"build", "--out", (Dir() / "x.graph").string(), "--up", "x"}), "--up",
                "build with a bad --up");
  ExpectFailure(Mograph({"serve", "--up", "sideways", "--port", "0"}), "--up", "serve with a bad --up");
  EXPECT_FALSE(fs::exists(Dir() / "x.graph"));
  // --up is stored with the graph and shown by info.
  const std::string zgraph = (Dir() / "z.graph").string();
  const Proc z = Mograph({"build", "--out", zgraph, "--up", "y", "--json"});
  ASSERT_EQ(z.status, 0) << z.err;
  EXPECT_EQ(json::parse(z.out)["params"]["up_axis"], "y");
  const Proc zi = Mograph({"info", zgraph, "--json"});
  ASSERT_EQ(zi.status, 0) << zi.err;
  EXPECT_EQ(json::parse(zi.out)["params"]["up_axis"], "y");
}

// info tells the formats apart by content: a graph file under any name, BVH text under
// any name, and a clear refusal of anything else.
TEST_F(CliTest, InfoDecidesByContentNotByName) {
  const std::string mgraph = (Dir() / "g.mgraph").string();
  fs::copy_file(Graph(), mgraph, fs::copy_options::overwrite_existing);
  const Proc g = Mograph({"info", mgraph, "--json"});
  ASSERT_EQ(g.status, 0) << g.err;
  EXPECT_EQ(json::parse(g.out)["format"], "mograph graph");
  const Proc g_text = Mograph({"info", mgraph});
  ASSERT_EQ(g_text.status, 0) << g_text.err;
  EXPECT_NE(g_text.out.find("mograph graph"), std::string::npos) << g_text.out;

  const std::string clip = (Dir() / "gen" / Listing(Dir() / "gen").front()).string();
  const std::string renamed = (Dir() / "clip.graph").string();  // BVH text under a graph's name
  fs::copy_file(clip, renamed, fs::copy_options::overwrite_existing);
  const Proc b = Mograph({"info", renamed, "--json"});
  ASSERT_EQ(b.status, 0) << b.err;
  EXPECT_EQ(json::parse(b.out)["format"], "bvh");
  // Lower-case keyword, a byte order mark and blank lines before it are still BVH.
  const std::string text = Slurp(clip);
  const std::string odd = File("odd_start.txt", "\xEF\xBB\xBF\r\n\n  hierarchy" + text.substr(text.find('\n')));
  const Proc o = Mograph({"info", odd, "--json"});
  EXPECT_EQ(o.status, 0) << o.err;

  ExpectFailure(Mograph({"info", File("notes.bvh", "just some notes\n")}),
                "unknown content (starts with \"just some notes\\x0a\"), expected one of: BVH text", "info of plain text");
  ExpectFailure(Mograph({"info", File("empty.mgraph", "")}), "empty file", "info of an empty file");
  ExpectFailure(Mograph({"info", File("hierarchyx.bvh", "HIERARCHYX\n")}), "unknown content",
                "info of a word that only starts like HIERARCHY");
  ExpectFailure(Mograph({"info", Dir().string()}), "is a directory", "info of a directory");
  // A truncated graph file is recognised by its magic and refused by the graph loader.
  const std::string bytes = Slurp(Graph());
  ExpectFailure(Mograph({"info", File("cut.bin", bytes.substr(0, 100))}), "graph file", "info of a truncated graph");
}

TEST_F(CliTest, GenerateAndConvert) {
  // generate: a folder that cannot be created (below a regular file).
  const std::string file = File("plain.txt", "x");
  ExpectFailure(Mograph({"generate", "--out", file + "/sub"}), "cannot create directory", "generate below a file");

  const std::string in = (Dir() / "gen" / Listing(Dir() / "gen").front()).string();
  const std::string out = (Dir() / "converted.bvh").string();
  const Proc c = Mograph({"convert", in, out, "--fps", "60"});
  ASSERT_EQ(c.status, 0) << c.err;
  auto a = core::ReadBvhFile(in);
  auto b = core::ReadBvhFile(out);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NEAR(b->fps(), 60, 1e-6);
  EXPECT_NEAR(b->duration(), a->duration(), 1.0 / 30);
  ExpectFailure(Mograph({"convert", (Dir() / "nope.bvh").string(), out}), "nope.bvh", "convert of a missing file");
  const std::string bad = File("bad.bvh", "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n");
  ExpectFailure(Mograph({"convert", bad, (Dir() / "bad_out.bvh").string()}), "bad.bvh", "convert of a broken file");
  EXPECT_FALSE(fs::exists(Dir() / "bad_out.bvh"));
}

// convert --relayout: the file holds the layout core::Relayout makes with the same seed,
// and its world positions are the input's (after the known z-up turn and scale).
TEST_F(CliTest, ConvertRelayout) {
  const std::string in = (Dir() / "gen" / Listing(Dir() / "gen").front()).string();
  const std::string out = (Dir() / "relayout.bvh").string();
  const std::string spec = "static-root,all-channels,bone-x,z-up,scale=0.01,orders=random,rename";
  const Proc c = Mograph({"convert", in, out, "--relayout", spec, "--seed", "7"});
  ASSERT_EQ(c.status, 0) << c.err;
  EXPECT_NE(c.err.find("re-read world positions within"), std::string::npos) << c.err;
  auto a = core::ReadBvhFile(in);
  auto b = core::ReadBvhFile(out);
  ASSERT_TRUE(a.ok() && b.ok());
  auto steps = core::ParseRelayoutSpec(spec);
  ASSERT_TRUE(steps.ok());
  core::RelayoutOptions seven;
  seven.seed = 7;
  auto r = core::Relayout(*a, *steps, seven);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(b->num_joints(), a->num_joints() + 1);
  for (int j = 0; j < b->num_joints(); ++j) {
    EXPECT_EQ(b->skeleton().joint(j).name, r->motion.skeleton().joint(j).name);
    EXPECT_EQ(b->skeleton().joint(j).channels, r->motion.skeleton().joint(j).channels);
    EXPECT_EQ(b->skeleton().joint(j).channels.size(), 6u);
  }
  auto err = core::MaxRelayoutError(*a, *r, *b);
  ASSERT_TRUE(err.ok()) << err.error().message;
  EXPECT_LT(*err, 1e-5 * core::MaxFrameExtent(*a));

  ExpectFailure(Mograph({"convert", in, (Dir() / "relayout_bad.bvh").string(), "--relayout", "static-root,upside-down"}),
                "item 2 'upside-down': unknown kind", "convert with an unknown relayout kind");
  ExpectFailure(Mograph({"convert", in, (Dir() / "relayout_bad.bvh").string(), "--relayout", "scale=0"}),
                "expected a scale factor", "convert with a zero scale");
  EXPECT_FALSE(fs::exists(Dir() / "relayout_bad.bvh"));
}

TEST_F(CliTest, SynthWritesBvhAndReport) {
  const std::string out = (Dir() / "walk.bvh").string(), report = (Dir() / "walk.json").string();
  const Proc r = Mograph({"synth", "--graph", Graph(), "--path", StraightPath(), "--out", out, "--report", report,
                         "--deadline-ms", "60000"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("progress"), std::string::npos) << r.out;
  auto m = core::ReadBvhFile(out);
  ASSERT_TRUE(m.ok()) << m.error().message;
  const json rep = json::parse(Slurp(report));
  EXPECT_EQ(rep["frames"].get<int>(), m->num_frames());
  EXPECT_NEAR(rep["fps"].get<double>(), m->fps(), 1e-6);  // Frame Time is written with 9 digits
  EXPECT_NEAR(rep["duration_s"].get<double>(), m->duration(), 1e-6);
  EXPECT_GE(rep["progress"].get<double>(), 0.98);
  EXPECT_LE(rep["path_error_mean_bl"].get<double>(), 0.1);
  EXPECT_LE(rep["path_error_mean_bl"].get<double>(), rep["path_error_max_bl"].get<double>());
  EXPECT_GE(rep["arc_error_max"].get<double>(), rep["arc_error_mean"].get<double>());
  EXPECT_GT(rep["arc_error_sum_sq"].get<double>(), 0);
  EXPECT_GT(rep["segments"].size(), 0u);
  EXPECT_GT(rep["search"]["expanded"].get<long long>(), 0);
  EXPECT_FALSE(rep["search"]["deadline_hit"].get<bool>());
  EXPECT_EQ(rep["deadline_ms"].get<int>(), 60000);
  EXPECT_TRUE(rep["warnings"].is_array());
  int frames = 0;
  for (const json& s : rep["segments"]) frames += s["end"].get<int>() - s["begin"].get<int>();
  EXPECT_EQ(frames, m->num_frames());
  // The character walks from the path's start to its end (the root's floor path).
  const auto tr = core::ComputeFloorTrajectory(*m, core::EstimateTravelFrame({&*m}));
  EXPECT_LT(tr.position.front().norm(), 1.0);
  EXPECT_NEAR(tr.position.back().y(), 600, 30);

  // Same seed, same output; another rate and the {"path": ...} form; a duration constraint.
  const std::string out2 = (Dir() / "walk2.bvh").string();
  const std::string wrapped = File("wrapped.json", R"({"path": [[0, 0], [0, 600]]})");
  const std::string timed = File("timed.json", R"({"duration_s": 5})");
  const Proc r2 = Mograph({"synth", "--graph", Graph(), "--path", wrapped, "--out", out2, "--deadline-ms", "60000",
                          "--fps", "60", "--seed", "0", "--constraints", timed});
  ASSERT_EQ(r2.status, 0) << r2.err;
  auto m2 = core::ReadBvhFile(out2);
  ASSERT_TRUE(m2.ok()) << m2.error().message;
  EXPECT_NEAR(m2->fps(), 60, 1e-6);
  EXPECT_NEAR(m2->duration(), 5.0, 1.0 / 60 + 1e-6);
  const Proc r3 = Mograph({"synth", "--graph", Graph(), "--path", StraightPath(), "--out", out2, "--deadline-ms", "60000"});
  ASSERT_EQ(r3.status, 0) << r3.err;
  EXPECT_EQ(Slurp(out2), Slurp(out));
  // A whole request body with its path, as the help says, without --path: the same walk.
  const std::string whole = File("whole.json", R"({"path": [[0, 0], [0, 600]], "deadline_ms": 60000, "seed": 0})");
  const Proc by_body = Mograph({"synth", "--graph", Graph(), "--constraints", whole, "--out", out2});
  ASSERT_EQ(by_body.status, 0) << by_body.err;
  EXPECT_EQ(Slurp(out2), Slurp(out));
  // --start: the walk's first segment is in that clip.
  const std::string report4 = (Dir() / "walk4.json").string();
  const Proc r4 = Mograph({"synth", "--graph", Graph(), "--path", StraightPath(), "--out", out2, "--report", report4,
                          "--deadline-ms", "60000", "--start", "walk_left_30:0"});
  ASSERT_EQ(r4.status, 0) << r4.err;
  EXPECT_EQ(json::parse(Slurp(report4))["segments"][0]["clip"].get<std::string>(), "walk_left_30");
  // --start in the source file's own frames or seconds, as the HTTP API's "start" takes them: the
  // same walk as the request body that says so, and not the walk from frame 0.
  const std::string by_frame_bvh = (Dir() / "walk_src_frame.bvh").string(), by_time_bvh = (Dir() / "walk_src_s.bvh").string();
  const std::string by_frame_json = (Dir() / "walk_src_frame.json").string();
  const Proc src_frame = Mograph({"synth", "--graph", Graph(), "--path", StraightPath(), "--out", by_frame_bvh, "--report",
                                  by_frame_json, "--deadline-ms", "60000", "--start", "walk_left_30:source_frame=60"});
  ASSERT_EQ(src_frame.status, 0) << src_frame.err;
  const Proc src_time = Mograph({"synth", "--graph", Graph(), "--path", StraightPath(), "--out", by_time_bvh,
                                 "--deadline-ms", "60000", "--start", "walk_left_30:source_time_s=2"});
  ASSERT_EQ(src_time.status, 0) << src_time.err;
  const std::string src_body = File("start_src.json", R"({"path": [[0, 0], [0, 600]], "deadline_ms": 60000,
                                                          "start": {"clip": "walk_left_30", "source_frame": 60}})");
  const Proc by_api_body = Mograph({"synth", "--graph", Graph(), "--constraints", src_body, "--out", out2});
  ASSERT_EQ(by_api_body.status, 0) << by_api_body.err;
  EXPECT_EQ(Slurp(by_frame_bvh), Slurp(out2));
  EXPECT_EQ(Slurp(by_time_bvh), Slurp(out2));  // 2 s at the clips' 30 fps is source frame 60
  EXPECT_NE(Slurp(by_frame_bvh), Slurp(out));  // the walk from the default start
  const json first = json::parse(Slurp(by_frame_json))["segments"][0];
  EXPECT_EQ(first["clip"].get<std::string>(), "walk_left_30");
  EXPECT_GT(first["source_begin"].get<int>(), 30);  // the node nearest source frame 60, not the clip's start
  // Path fitting is on by default (the report says what it changed); --no-path-fitting keeps the searched walk.
  EXPECT_TRUE(rep["fitting"]["applied"].get<bool>());
  EXPECT_LE(rep["fitting"]["max_speed_change"].get<double>(), 0.15 + 1e-9);
  const std::string report5 = (Dir() / "walk5.json").string();
  const Proc r5 = Mograph({"synth", "--graph", Graph(), "--path", StraightPath(), "--out", out2, "--report", report5,
                          "--deadline-ms", "60000", "--no-path-fitting"});
  ASSERT_EQ(r5.status, 0) << r5.err;
  const json rep5 = json::parse(Slurp(report5));
  EXPECT_FALSE(rep5["fitting"]["applied"].get<bool>());
  EXPECT_EQ(rep5["frames"].get<int>(), rep["frames"].get<int>());  // the same walk, not bent
  EXPECT_NE(Slurp(out2), Slurp(out));
}

// A walk that stops short of the path's end (1 s of motion for 6 m): exit 0, the
// BVH written, and the warning on stderr as well as in the report.
TEST_F(CliTest, SynthWarnsOnStderrWhenTheWalkStopsShort) {
  const std::string out = (Dir() / "short.bvh").string(), report = (Dir() / "short.json").string();
  const std::string timed = File("short_c.json", R"({"duration_s": 1})");
  const Proc r = Mograph({"synth", "--graph", Graph(), "--path", StraightPath(), "--out", out, "--report", report,
                          "--deadline-ms", "60000", "--constraints", timed});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("synth: warning: path: the walk stops short: progress"), std::string::npos) << r.err;
  const json rep = json::parse(Slurp(report));
  bool path_met = true;
  for (const json& c : rep["constraints"])
    if (c["kind"] == "path") path_met = c["satisfied"].get<bool>();
  EXPECT_FALSE(path_met);
  // A walk that reaches the end warns about nothing.
  const Proc full = Mograph({"synth", "--graph", Graph(), "--path", StraightPath(), "--out", out, "--deadline-ms", "60000"});
  ASSERT_EQ(full.status, 0) << full.err;
  EXPECT_EQ(full.err.find("warning"), std::string::npos) << full.err;
}

// `mograph serve` as started from a shell until its first lines are out, then
// SIGTERM; returns its stderr. `env` is prefixed to the command ("NAME=value ").
std::string ServeLines(const std::string& env, const std::vector<std::string>& args) {
  static int n = 0;
  std::string name = "serve";
  name += std::to_string(n++);
  name += ".err";
  const fs::path err = test::TempDir() / name;
  std::string cmd = env;
  cmd += Quote(MOGRAPH_EXE);
  cmd += " serve --port 0";
  for (const std::string& a : args) {
    cmd += ' ';
    cmd += Quote(a);
  }
  const std::string log = Quote(err.string());
  cmd += " 2>";
  cmd += log;
  cmd += " </dev/null & pid=$!; i=0; while [ $i -lt 600 ] && ! grep -q 'serve: try:\\|no graph to try' ";
  cmd += log;
  cmd += "; do sleep 0.1; i=$((i+1)); done; kill -TERM $pid; wait $pid";
  std::string shell = "sh -c ";
  shell += Quote(cmd);
  const int raw = std::system(shell.c_str());
  EXPECT_TRUE(WIFEXITED(raw) && WEXITSTATUS(raw) == 0) << Slurp(err);
  return Slurp(err);
}

// The server's "try:" line: a curl that fails loudly on an HTTP error, with the
// token header (never the token) when writes need one, and none at all when the
// store has no graph to try.
TEST_F(CliTest, ServeTryLine) {
  const std::string plain = ServeLines("", {"--data-dir", (Dir() / "serve_plain").string(), "--quiet"});
  EXPECT_NE(plain.find("serve: try: curl -sS --fail-with-body -X POST 127.0.0.1:"), std::string::npos) << plain;
  EXPECT_NE(plain.find("/v1/graphs/default/synthesize -d '{\"path\":[[0,0],[400,0],[400,400]]}' -o walk.bvh"),
            std::string::npos)
      << plain;
  EXPECT_EQ(plain.find("Authorization"), std::string::npos) << plain;

  const std::string token = ServeLines("MOGRAPH_TOKEN=s3cr3t-value ", {"--data-dir", (Dir() / "serve_token").string()});
  EXPECT_NE(token.find("-H \"Authorization: Bearer $MOGRAPH_TOKEN\""), std::string::npos) << token;
  EXPECT_EQ(token.find("s3cr3t-value"), std::string::npos) << token;

  const std::string file = (Dir() / "token.txt").string();
  Write(file, "another-secret\n");
  const std::string from_file = ServeLines("", {"--data-dir", (Dir() / "serve_token").string(), "--token-file", file});
  EXPECT_NE(from_file.find("-H \"Authorization: Bearer $(head -n1 " + file + ")\""), std::string::npos) << from_file;
  EXPECT_EQ(from_file.find("another-secret"), std::string::npos) << from_file;

  const std::string empty = ServeLines("", {"--data-dir", (Dir() / "serve_empty").string(), "--no-default"});
  EXPECT_EQ(empty.find("try:"), std::string::npos) << empty;
  EXPECT_NE(empty.find("serve: no graph to try yet (--no-default"), std::string::npos) << empty;
  // --no-default on a store that holds the `default` an earlier serve built: not served, no try line for it.
  const std::string hidden = ServeLines("", {"--data-dir", (Dir() / "serve_plain").string(), "--no-default"});
  EXPECT_NE(hidden.find("--no-default: not serving stored graph"), std::string::npos) << hidden;
  EXPECT_EQ(hidden.find("try:"), std::string::npos) << hidden;

  // --max-body-mb still works, as the MiB it always was, with a note.
  const std::string old_flag =
      ServeLines("", {"--data-dir", (Dir() / "serve_empty").string(), "--no-default", "--max-body-mb", "8"});
  EXPECT_NE(old_flag.find("--max-body-mb is deprecated"), std::string::npos) << old_flag;
}

// synth's messages name the input an error came from by the error's field,
// never by its text: "path fitting: ..." (no field) is not the path file's,
// "start_position" is not --start's (tools/cli_attribute.h).
TEST(CliAttributeTest, ByFieldNotByMessageText) {
  const cli::SynthInputs paths_only{"p.json", "", "", false};
  EXPECT_EQ(cli::AttributeError(MakeError(ErrorCode::kInternal, "path fitting: factorisation failed"), paths_only),
            "synth: path fitting: factorisation failed");
  EXPECT_EQ(cli::AttributeError(MakeFieldError(ErrorCode::kInvalidArgument, "path[3]", "not finite"), paths_only),
            "synth: p.json: path[3]: not finite");
  const cli::SynthInputs all{"p.json", "walk:3", "c.json", false};
  EXPECT_EQ(cli::AttributeError(MakeFieldError(ErrorCode::kInvalidArgument, "start.clip", "unknown clip 'x'"), all),
            "synth: --start walk:3: start.clip: unknown clip 'x'");
  EXPECT_EQ(cli::AttributeError(MakeFieldError(ErrorCode::kInvalidArgument, "start_position", "not finite"), all),
            "synth: c.json: start_position: not finite");
  EXPECT_EQ(cli::AttributeError(MakeError(ErrorCode::kInternal, "path fitting: factorisation failed"), all),
            "synth: c.json: path fitting: factorisation failed");
  // The constraints-object form: the file's fields are the object's own.
  const cli::SynthInputs object{"p.json", "", "c.json", true};
  EXPECT_EQ(cli::AttributeError(MakeFieldError(ErrorCode::kInvalidArgument, "constraints.poses[0].time_s", "negative"),
                                object),
            "synth: c.json: poses[0].time_s: negative");
  EXPECT_EQ(cli::AttributeError(MakeFieldError(ErrorCode::kInvalidArgument, "constraints", "expected object"), object),
            "synth: c.json: expected object");
}

TEST_F(CliTest, SynthBadInput) {
  const std::string out = (Dir() / "bad_out.bvh").string();
  Write(out, "previous content");
  const std::string path = StraightPath();
  auto synth = [&](const std::string& graph, const std::string& p, std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"synth", "--graph", graph, "--path", p, "--out", out, "--report",
                                     (Dir() / "bad_report.json").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return Mograph(args);
  };
  const std::string one = File("one.json", "[[0, 0]]");
  ExpectFailure(synth(Graph(), one), "one.json: path: expected at least 2 points, got 1", "one point");
  const std::string nan = File("nan.json", "[[0, 0], [NaN, 1]]");
  ExpectFailure(synth(Graph(), nan), "nan.json: malformed JSON", "NaN");
  const std::string huge = File("huge.json", "[[0, 0], [1e400, 1]]");
  ExpectFailure(synth(Graph(), huge), "huge.json", "overflowing number");
  const std::string str = File("str.json", R"([[0, 0], [0, "1"]])");
  ExpectFailure(synth(Graph(), str), "str.json: path[1][1]: expected number, got string", "string coordinate");
  const std::string extra = File("extra.json", R"({"path": [[0, 0], [0, 1]], "speed": 2})");
  ExpectFailure(synth(Graph(), extra), "extra.json: speed: unknown field", "unknown field in the path file");
  ExpectFailure(synth(Graph(), (Dir() / "absent.json").string()), "absent.json: no such file", "missing path file");

  const std::string clip = File("clip.json", R"({"poses": [{"clip": "no_such_clip", "frame": 0, "time_s": 1}]})");
  ExpectFailure(synth(Graph(), path, {"--constraints", clip}), "clip.json: poses[0].clip: unknown clip 'no_such_clip'",
                "unknown clip");
  const std::string name = Listing(Dir() / "gen").front().substr(0, Listing(Dir() / "gen").front().size() - 4);
  const std::string frame =
      File("frame.json", R"({"poses": [{"clip": ")" + name + R"(", "frame": 100000, "time_s": 1}]})");
  ExpectFailure(synth(Graph(), path, {"--constraints", frame}), "frame.json: poses[0].frame: 100000 outside clip",
                "pose frame outside the clip");
  const std::string typo = File("typo.json", R"({"duration": 5})");
  ExpectFailure(synth(Graph(), path, {"--constraints", typo}), "typo.json: duration: unknown field", "typo");
  const std::string far = File("far.json", R"({"locations": [{"position": [100000, 0], "time_s": 1}]})");
  ExpectFailure(synth(Graph(), path, {"--constraints", far}), "far.json: locations[0]", "unreachable location");
  const std::string start = File("start.json", R"({"constraints": {}, "start": {"clip": "nope"}})");
  ExpectFailure(synth(Graph(), path, {"--constraints", start}), "start.json: start.clip: unknown clip 'nope'",
                "unknown start clip in a request body");
  ExpectFailure(synth(Graph(), path, {"--start", "nope:3"}), "--start nope:3: start.clip: unknown clip 'nope'",
                "unknown --start clip");
  ExpectFailure(synth(Graph(), path, {"--start", "walk_straight:x"}),
                "--start: expected CLIP, CLIP:FRAME, CLIP:source_frame=N or CLIP:source_time_s=S (FRAME, N whole "
                "numbers >= 0, S seconds >= 0), got 'walk_straight:x'",
                "bad --start frame");
  for (const char* bad : {"walk_straight:source_frame=", "walk_straight:source_frame=1.5", "walk_straight:source_time_s=-1",
                          "walk_straight:source_time_s=nan", "walk_straight:seconds=2"})
    ExpectFailure(synth(Graph(), path, {"--start", bad}), std::string("got '") + bad + "'", bad);
  ExpectFailure(synth(Graph(), path, {"--start", "walk_straight:source_frame=100000"}),
                "--start walk_straight:source_frame=100000: start.source_frame: 100000 of clip 'walk_straight' is not in "
                "the graph",
                "--start source frame past the clip");
  // A body's start_heading_rad is the body's, not --start's (the field is not "start").
  const std::string heading = File("heading.json", R"({"constraints": {}, "start_heading_rad": "north"})");
  ExpectFailure(synth(Graph(), path, {"--constraints", heading, "--start", "walk_straight"}),
                "synth: " + heading + ": start_heading_rad: expected number, got string",
                "start_heading_rad with --start given");
  const std::string body = File("body.json", R"({"path": [[0, 0], [1, 1]], "constraints": {}})");
  ExpectFailure(synth(Graph(), path, {"--constraints", body}), "body.json: path: given twice (here and --path", "two paths");
  const std::string bad_body = File("bad_body.json", R"({"path": [[0, 0]], "seed": 1})");
  ExpectFailure(Mograph({"synth", "--graph", Graph(), "--constraints", bad_body, "--out", out}),
                "bad_body.json: path: expected at least 2 points, got 1", "a request body's own path, attributed to it");
  ExpectFailure(Mograph({"synth", "--graph", Graph(), "--out", out}), "--path: required", "no path at all");

  const std::string garbage = File("garbage.graph", "this is not a graph file at all, just some text");
  ExpectFailure(synth(garbage, path), "garbage.graph", "corrupt graph");
  std::string bytes = Slurp(Graph());
  bytes.resize(bytes.size() / 2);
  const std::string half = File("half.graph", bytes);
  ExpectFailure(synth(half, path), "half.graph", "truncated graph");
  ExpectFailure(synth((Dir() / "none.graph").string(), path), "none.graph", "missing graph");
  ExpectFailure(Mograph({"synth", "--graph", Graph(), "--path", path, "--out", (Dir() / "no_dir" / "x.bvh").string()}),
                "synth: --out: ", "unwritable output");

  // Usage errors (CLI11): exit status 2.
  EXPECT_EQ(synth(Graph(), path, {"--fps", "0"}).status, 2);
  EXPECT_EQ(synth(Graph(), path, {"--deadline-ms", "-5"}).status, 2);
  EXPECT_EQ(Mograph({"synth", "--graph", Graph(), "--path", path}).status, 2);  // no --out

  // Nothing was written: the old output is intact, no report, no temp files.
  EXPECT_EQ(Slurp(out), "previous content");
  EXPECT_FALSE(fs::exists(Dir() / "bad_report.json"));
  for (const std::string& f : Listing(Dir()))
    EXPECT_EQ(f.find(".tmp."), std::string::npos) << f;
}

}  // namespace
}  // namespace mg
