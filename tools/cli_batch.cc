// mograph batch --graph GRAPH --jobs JOBS.jsonl --out DIR [--shard I/N] [--shard-count N]
//   [--threads T] [--log FILE]
// Batch synthesis: one request per line of JOBS.jsonl, each the JSON body of
// POST /v1/graphs/{id}/synthesize (read by the same parser, api/synthesize_request_json.h),
// plus an optional "id" (1-100 characters of A-Z a-z 0-9 . _ -, not starting with '.')
// naming the outputs; without it the id is "line_NNNNNN" (the 1-based line number).
// Blank lines are skipped (they still count for line numbers). "format" is accepted and
// ignored: every job writes both
//   DIR/ID.bvh    the motion (the request's "precision"),
//   DIR/ID.json   the report of format "json" (api/report_json.h, plus "deadline_ms")
//                 and a "job" object: id, line, request_fnv1a64 (the line's bytes),
//                 graph_fnv1a64 (the graph file's payload checksum), bvh_bytes, bvh_fnv1a64.
// Both are written atomically (temp + rename), the BVH first: a job is complete when
// its report exists and records this line, this graph and the BVH's size and checksum
// as they are on disk. Complete jobs are skipped on a rerun, anything else is redone
// (temp files of an interrupted run are removed first), so a killed run resumes.
//
// Sharding: job k (0-based, in file order, blank lines not counted) belongs to shard
// k mod N; --shard defaults from a Slurm array or a Kubernetes Indexed Job
// (tools/cli_shard.h), so one command line serves both. Shards may share DIR. Every
// shard reads every line (ids must be unique over the whole file: a repeated id fails
// its later lines, the same way in every shard).
//
// Threads: --threads, default every usable core (tools/cli_shard.h UsableCores); each
// job's search is single-threaded and the graph is shared read-only.
//
// Log: one JSON object per line, appended to --log (default DIR/log.shard-I-of-N.jsonl):
//   {"event":"start", ...}, one {"event":"job","status":"ok"|"skipped"|"failed"|"cancelled",...}
//   per job, then {"event":"summary",...}. The summary line is also printed on stdout;
//   progress goes to stderr.
// Exit status: 0 when every job of the shard is ok or skipped; 3 when any failed or was
// cancelled (SIGINT / SIGTERM stop the run: running searches are cancelled, no new job
// starts) after finishing the others; 1 (one "mograph: error:" line) when nothing could
// run: unreadable graph or jobs file, DIR not creatable, bad shard.
#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fmt/format.h>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "api/json_fields.h"
#include "api/report_json.h"
#include "api/synthesize_request_json.h"
#include "core/bvh_writer.h"
#include "core/file_io.h"
#include "core/format.h"
#include "graph/graph_file.h"
#include "graph/parallel.h"
#include "graph/synthesis.h"
#include "tools/cli.h"
#include "tools/cli_shard.h"
#include "tools/cli_util.h"

namespace mg::cli {
namespace {

namespace fs = std::filesystem;
using api::Json;

constexpr size_t kMaxJobsFileBytes = size_t{1} << 30;
constexpr size_t kMaxReportBytes = size_t{64} << 20;
constexpr size_t kMaxIdLength = 100;

struct BatchArgs {
  std::string graph, jobs, out, log;
  std::optional<std::string> shard;
  std::optional<int> shard_count;
  int threads = 0;  // 0: UsableCores()
};

// One non-blank line of the jobs file.
struct Job {
  int line = 0;             // 1-based line number in the file
  std::string id;
  std::string_view text;    // the line (without its newline), into the file's bytes
  uint64_t checksum = 0;    // Fnv1a64(text)
  std::string error;        // set when the line is unusable (bad JSON or id, repeated id)
};

std::string DefaultId(int line) { return fmt::format("line_{:06}", line); }

// "" when `id` may name files, else what is wrong with it.
std::string IdProblem(const std::string& id) {
  if (id.empty() || id.size() > kMaxIdLength)
    return "expected 1-" + std::to_string(kMaxIdLength) + " characters, got " + std::to_string(id.size());
  if (id[0] == '.') return "must not start with '.', got '" + id + "'";
  for (char c : id)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-'))
      return "expected only A-Z a-z 0-9 . _ -, got '" + id + "'";
  return {};
}

// Splits the file into jobs, names them and checks that ids are unique.
std::vector<Job> ScanJobs(std::string_view bytes) {
  std::vector<Job> jobs;
  std::unordered_map<std::string, int> first_line;
  int line = 0;
  size_t pos = 0;
  while (pos < bytes.size()) {
    size_t end = bytes.find('\n', pos);
    if (end == std::string_view::npos) end = bytes.size();
    std::string_view text = bytes.substr(pos, end - pos);
    pos = end + 1;
    ++line;
    if (!text.empty() && text.back() == '\r') text.remove_suffix(1);
    if (text.find_first_not_of(" \t") == std::string_view::npos) continue;
    Job j;
    j.line = line;
    j.text = text;
    j.checksum = graph::Fnv1a64(text);
    j.id = DefaultId(line);
    auto json = api::ParseJson(text, "line " + std::to_string(line));
    if (!json.ok()) {
      j.error = json.error().message;
    } else if (!json->is_object()) {
      j.error = "line " + std::to_string(line) + ": expected a request object, got " + api::JsonTypeName(*json);
    } else if (json->contains("id")) {
      const Json& id = (*json)["id"];
      if (!id.is_string()) {
        j.error = "line " + std::to_string(line) + ": id: expected string, got " + api::JsonTypeName(id);
      } else if (const std::string p = IdProblem(id.get<std::string>()); !p.empty()) {
        j.error = "line " + std::to_string(line) + ": id: " + p;
      } else {
        j.id = id.get<std::string>();
      }
    }
    // The id names files even when the line is bad (its failure is logged under it);
    // a repeated one fails the later line.
    if (j.error.empty()) {
      auto [it, inserted] = first_line.emplace(j.id, line);
      if (!inserted)
        j.error = "line " + std::to_string(line) + ": id: '" + j.id + "' already used at line " +
                  std::to_string(it->second);
    }
    jobs.push_back(std::move(j));
  }
  return jobs;
}

// The graph file's payload checksum (header bytes 24..31, little-endian), which
// ParseGraph has verified against the payload.
uint64_t PayloadChecksum(std::string_view bytes) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(bytes[24 + i]);
  return v;
}

std::string NowIso() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// Appends whole lines to the log, one write(2) each (O_APPEND), so concurrent
// shards sharing a log file never interleave within a line.
class JsonLinesLog {
 public:
  explicit JsonLinesLog(const std::string& path) : path_(path) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd_ < 0) Fail("batch: --log " + path + ": cannot open: " + std::strerror(errno));
  }
  ~JsonLinesLog() {
    if (fd_ >= 0) ::close(fd_);
  }
  JsonLinesLog(const JsonLinesLog&) = delete;
  JsonLinesLog& operator=(const JsonLinesLog&) = delete;
  void Write(const Json& record) {
    const std::string line = api::DumpJson(record) + "\n";
    std::lock_guard<std::mutex> lock(mu_);
    size_t done = 0;
    while (done < line.size()) {
      const ssize_t n = ::write(fd_, line.data() + done, line.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        if (!warned_) Progress("batch: warning: --log " + path_ + ": write failed: " + std::strerror(errno));
        warned_ = true;
        return;
      }
      done += static_cast<size_t>(n);
    }
  }

 private:
  std::string path_;
  int fd_ = -1;
  std::mutex mu_;
  bool warned_ = false;
};

std::atomic<bool> g_stop{false};
extern "C" void OnStopSignal(int) { g_stop.store(true); }

struct Context {
  const BatchArgs* args = nullptr;
  graph::ServingGraphPtr serving;  // the graph and its tables, built once at load
  uint64_t graph_checksum = 0;
  fs::path dir;
};

fs::path BvhPath(const Context& c, const Job& j) { return c.dir / (j.id + ".bvh"); }
fs::path ReportPath(const Context& c, const Job& j) { return c.dir / (j.id + ".json"); }

// True when the job's outputs on disk are those of this line on this graph.
bool Complete(const Context& c, const Job& j) {
  std::error_code ec;
  if (!fs::is_regular_file(ReportPath(c, j), ec) || !fs::is_regular_file(BvhPath(c, j), ec)) return false;
  auto text = core::ReadFileToString(ReportPath(c, j), kMaxReportBytes);
  if (!text.ok()) return false;
  auto rep = api::ParseJson(text.value(), "report");
  if (!rep.ok() || !rep->is_object() || !rep->contains("job") || !(*rep)["job"].is_object()) return false;
  const Json& job = (*rep)["job"];
  auto str = [&job](const char* key) {
    return job.contains(key) && job[key].is_string() ? job[key].get<std::string>() : std::string();
  };
  if (str("id") != j.id || str("request_fnv1a64") != core::Hex64(j.checksum) || str("graph_fnv1a64") != core::Hex64(c.graph_checksum))
    return false;
  if (!job.contains("bvh_bytes") || !job["bvh_bytes"].is_number_unsigned()) return false;
  const uint64_t bytes = job["bvh_bytes"].get<uint64_t>();
  if (fs::file_size(BvhPath(c, j), ec) != bytes || ec) return false;
  auto bvh = core::ReadFileToString(BvhPath(c, j), bytes + 1);
  return bvh.ok() && str("bvh_fnv1a64") == core::Hex64(graph::Fnv1a64(bvh.value()));
}

struct Outcome {
  std::string status;  // ok, failed, cancelled
  std::string error;
  Json fields = Json::object();  // headline figures for the log
};

Outcome RunJob(const Context& c, const Job& j) {
  Outcome o;
  auto fail = [&o](std::string message) {
    o.status = "failed";
    o.error = OneLine(message);
    return o;
  };
  if (!j.error.empty()) return fail(j.error);
  const std::string where = "line " + std::to_string(j.line) + ": ";
  auto body = api::ParseJson(j.text, "line " + std::to_string(j.line));
  if (!body.ok()) return fail(body.error().message);
  body->erase("id");
  api::SynthesizeLimits limits;
  limits.deadline_cap_ms = std::numeric_limits<int>::max();  // no server to protect: the request's own deadline
  limits.max_expansions_cap = std::numeric_limits<long long>::max();
  auto call = api::SynthesizeCallFromJson(*body, limits);
  if (!call.ok()) return fail(where + call.error().message);
  const graph::SynthesisRequest& req = call->request;
  if (const Status s = graph::ValidateRequest(c.serving->graph(), req); !s.ok()) return fail(where + s.error().message);
  auto result = graph::Synthesize(*c.serving, req, graph::SynthesisOptions{}, &g_stop);
  if (!result.ok()) {
    if (result.error().code == ErrorCode::kCancelled) {
      o.status = "cancelled";
      o.error = "stopped by a signal before it finished";
      return o;
    }
    return fail(where + result.error().message);
  }
  core::BvhWriteOptions write;
  write.precision = call->precision;
  const std::string bvh = core::FormatBvh(result->motion, write);
  // WriteBvhFile validates the motion (finite values, names) before writing the same text.
  if (const Status s = core::WriteBvhFile(result->motion, BvhPath(c, j), write); !s.ok())
    return fail(where + s.error().message);
  const graph::SynthesisReport& rep = result->report;
  Json report = api::SynthesisResponseReport(rep, req.deadline_ms);
  report["job"] = {{"id", j.id},
                   {"line", j.line},
                   {"request_fnv1a64", core::Hex64(j.checksum)},
                   {"graph_fnv1a64", core::Hex64(c.graph_checksum)},
                   {"bvh_bytes", static_cast<uint64_t>(bvh.size())},
                   {"bvh_fnv1a64", core::Hex64(graph::Fnv1a64(bvh))}};
  if (const Status s = core::WriteFileAtomic(ReportPath(c, j), api::DumpJson(report, 2) + "\n"); !s.ok())
    return fail(where + s.error().message);
  o.status = "ok";
  o.fields = {{"frames", rep.frames},
              {"duration_s", rep.duration_s},
              {"progress", rep.progress},
              {"path_error_mean_bl", rep.path_error_mean_bl},
              {"transitions", rep.transitions_used},
              {"deadline_hit", rep.search.deadline_hit},
              {"warnings", rep.warnings.size()}};
  return o;
}

// Removes "<ID>.bvh.tmp.*" / "<ID>.json.tmp.*" left by a killed run, for this shard's ids.
int RemoveStaleTemps(const fs::path& dir, const std::unordered_set<std::string>& ids) {
  int removed = 0;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    for (const char* ext : {".bvh.tmp.", ".json.tmp."}) {
      const size_t at = name.rfind(ext);
      if (at != std::string::npos && ids.count(name.substr(0, at)) && fs::remove(it->path(), ec)) ++removed;
    }
  }
  return removed;
}

// SIGINT / SIGTERM: running jobs finish, the others are logged as cancelled.
void InstallStopHandlers() {
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

// The log's first record: the inputs, the shard and its jobs.
Json StartRecord(const Context& c, const ShardSpec& shard, size_t jobs_in_file, size_t jobs, int threads, int removed) {
  const BatchArgs& a = *c.args;
  return {{"event", "start"},
          {"time", NowIso()},
          {"graph", a.graph},
          {"graph_fnv1a64", core::Hex64(c.graph_checksum)},
          {"jobs_file", a.jobs},
          {"jobs_in_file", jobs_in_file},
          {"shard", shard.ToString()},
          {"shard_from", shard.source},
          {"jobs", jobs},
          {"threads", threads},
          {"stale_temps_removed", removed}};
}

void BatchMain(const BatchArgs& a) {
  const ShardSpec shard = ResolveShard("batch", a.shard, a.shard_count);
  const int threads = a.threads > 0 ? a.threads : UsableCores();

  auto jobs_text = core::ReadFileToString(a.jobs, kMaxJobsFileBytes);
  if (!jobs_text.ok()) Fail("batch: --jobs: " + jobs_text.error().message);
  const std::vector<Job> all = ScanJobs(jobs_text.value());
  std::vector<const Job*> mine;
  for (size_t k = 0; k < all.size(); ++k)
    if (static_cast<int>(k % static_cast<size_t>(shard.count)) == shard.index) mine.push_back(&all[k]);

  Context c;
  c.args = &a;
  c.dir = a.out;
  auto graph_bytes = core::ReadFileToString(a.graph, std::numeric_limits<size_t>::max());
  if (!graph_bytes.ok()) Fail("batch: --graph: " + graph_bytes.error().message);
  const graph::LoadedGraph g = Unwrap(graph::ParseGraph(graph_bytes.value(), a.graph));
  c.serving = graph::ServingGraph::Make(g.graph, g.matching);
  c.graph_checksum = PayloadChecksum(graph_bytes.value());
  graph_bytes.value() = std::string();  // the parsed graph holds what it needs

  // Only once the inputs are good: a failed start leaves nothing behind.
  std::error_code ec;
  fs::create_directories(c.dir, ec);
  if (ec || !fs::is_directory(c.dir)) Fail("batch: --out " + a.out + ": cannot create directory: " + ec.message());

  const std::string log_path =
      a.log.empty() ? (c.dir / fmt::format("log.shard-{}-of-{}.jsonl", shard.index, shard.count)).string() : a.log;
  JsonLinesLog log(log_path);

  std::unordered_set<std::string> ids;
  for (const Job* j : mine) ids.insert(j->id);
  const int removed = RemoveStaleTemps(c.dir, ids);

  InstallStopHandlers();
  log.Write(StartRecord(c, shard, all.size(), mine.size(), threads, removed));
  Progress(fmt::format("batch: shard {} ({}): {} of {} jobs, {} threads, graph {}", shard.ToString(),
                  shard.source, mine.size(), all.size(), threads, a.graph));

  const auto t0 = std::chrono::steady_clock::now();
  std::atomic<int> ok{0}, skipped{0}, failed{0}, cancelled{0}, done{0};
  auto run_job = [&](size_t k) {
    const Job& j = *mine[k];
    const auto start = std::chrono::steady_clock::now();
    Outcome o;
    if (g_stop.load()) {
      o.status = "cancelled";
      o.error = "not started: stopped by a signal";
    } else if (j.error.empty() && Complete(c, j)) {
      o.status = "skipped";
    } else {
      o = RunJob(c, j);
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    Json rec = {{"event", "job"}, {"id", j.id}, {"line", j.line}, {"status", o.status}, {"seconds", seconds}};
    if (!o.error.empty()) rec["error"] = o.error;
    if (o.status == "ok") {
      rec.update(o.fields);
      rec["bvh"] = BvhPath(c, j).string();
      rec["report"] = ReportPath(c, j).string();
    }
    log.Write(rec);
    std::atomic<int>& counter = o.status == "ok"        ? ok
                                : o.status == "skipped" ? skipped
                                : o.status == "failed"  ? failed
                                                        : cancelled;
    ++counter;
    const int n = ++done;
    if (o.status != "skipped" || n == static_cast<int>(mine.size()))
      Progress(fmt::format("batch: [{}/{}] {} {} ({:.2f} s){}{}", n, mine.size(), j.id, o.status, seconds,
                      o.error.empty() ? "" : ": ", o.error));
  };
  // Jobs are handed out one at a time as threads free up (graph/parallel.h).
  const int n_threads = std::max(1, std::min<int>(threads, static_cast<int>(std::max<size_t>(mine.size(), 1))));
  graph::ParallelFor(n_threads, mine.size(), 1, [&](const graph::ParallelChunk& chunk) {
    for (size_t k = chunk.begin; k < chunk.end; ++k) run_job(k);
  });
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  Json summary = {{"event", "summary"},  {"time", NowIso()},         {"shard", shard.ToString()},
                  {"jobs", mine.size()}, {"ok", ok.load()},         {"skipped", skipped.load()},
                  {"failed", failed.load()}, {"cancelled", cancelled.load()}, {"seconds", seconds},
                  {"threads", n_threads}, {"out", a.out},            {"log", log_path}};
  log.Write(summary);
  std::cout << api::DumpJson(summary) << std::endl;
  SetExitCode(failed.load() + cancelled.load() > 0 ? 3 : 0);
}

}  // namespace

void AddBatchCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "batch", "Synthesize many requests (JSON lines, the HTTP body) on one graph: a BVH and a report per job");
  auto a = std::make_shared<BatchArgs>();
  cmd->add_option("--graph", a->graph, "Graph file (from 'mograph build')")->required();
  cmd->add_option("--jobs", a->jobs,
                  "JSON lines: one synthesize request body per line, optional \"id\" naming the outputs")
      ->required();
  cmd->add_option("--out", a->out, "Folder for ID.bvh, ID.json and the log (created; shards may share it)")
      ->required();
  cmd->add_option("--shard", a->shard,
                  "This process's share, I/N: jobs k with k mod N = I (default: from SLURM_ARRAY_TASK_ID / "
                  "SLURM_ARRAY_TASK_COUNT, or JOB_COMPLETION_INDEX and --shard-count, else 0/1)");
  cmd->add_option("--shard-count", a->shard_count,
                  "Number of shards with JOB_COMPLETION_INDEX (Kubernetes Indexed Job); default MOGRAPH_SHARD_COUNT");
  cmd->add_option("--threads", a->threads, "Jobs run at once (default: every usable core)")
      ->check(CLI::Range(1, 1024));
  cmd->add_option("--log", a->log, "JSON-lines log to append to (default OUT/log.shard-I-of-N.jsonl)");
  cmd->callback([a] { BatchMain(*a); });
}

}  // namespace mg::cli
