#include "tools/cli_shard.h"

#include <sched.h>

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string_view>
#include <thread>

#include "tools/cli_util.h"

namespace mg::cli {
namespace {

constexpr int kMaxShards = 1'000'000;

// A whole decimal integer in [lo, hi], or nullopt.
std::optional<long long> ParseInt(std::string_view s, long long lo, long long hi) {
  const std::optional<long long> v = ParseWhole<long long>(s);
  if (!v || *v < lo || *v > hi) return std::nullopt;
  return v;
}

std::optional<std::string> Env(const char* name) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0') return std::nullopt;
  return std::string(v);
}

// An environment variable that must be an integer in [lo, hi] when set.
std::optional<long long> EnvInt(const std::string& command, const char* name, long long lo, long long hi) {
  const auto v = Env(name);
  if (!v) return std::nullopt;
  const auto n = ParseInt(*v, lo, hi);
  if (!n)
    Fail(command + ": " + name + ": expected an integer in " + std::to_string(lo) + ".." + std::to_string(hi) +
         ", got '" + *v + "'");
  return n;
}

void CheckCount(const std::string& command, const ShardSpec& s, const std::optional<int>& count_flag) {
  if (count_flag && *count_flag != s.count)
    Fail(command + ": --shard-count " + std::to_string(*count_flag) + " disagrees with " + s.source + " (" +
         s.ToString() + ")");
}

// ceil(quota / period) from a cgroup v2 cpu.max file ("max 100000" = no limit).
std::optional<int> CgroupQuota(const std::string& file) {
  std::ifstream in(file);
  std::string quota, period;
  if (!(in >> quota >> period) || quota == "max") return std::nullopt;
  const auto q = ParseInt(quota, 1, 1LL << 50), p = ParseInt(period, 1, 1LL << 50);
  if (!q || !p) return std::nullopt;
  return static_cast<int>(std::max<long long>(1, (*q + *p - 1) / *p));
}

}  // namespace

std::optional<ShardSpec> ParseShard(const std::string& text) {
  const size_t slash = text.find('/');
  if (slash == std::string::npos) return std::nullopt;
  const auto n = ParseInt(std::string_view(text).substr(slash + 1), 1, kMaxShards);
  if (!n) return std::nullopt;
  const auto i = ParseInt(std::string_view(text).substr(0, slash), 0, *n - 1);
  if (!i) return std::nullopt;
  return ShardSpec{static_cast<int>(*i), static_cast<int>(*n), "--shard"};
}

ShardSpec ResolveShard(const std::string& command, const std::optional<std::string>& flag,
                       const std::optional<int>& count_flag) {
  if (count_flag && (*count_flag < 1 || *count_flag > kMaxShards))
    Fail(command + ": --shard-count: expected 1.." + std::to_string(kMaxShards) + ", got " +
         std::to_string(*count_flag));
  if (flag) {
    auto s = ParseShard(*flag);
    if (!s) Fail(command + ": --shard: expected I/N with 0 <= I < N (e.g. 0/4), got '" + *flag + "'");
    CheckCount(command, *s, count_flag);
    return *s;
  }
  if (const auto id = EnvInt(command, "SLURM_ARRAY_TASK_ID", 0, 1LL << 31)) {
    const auto count = EnvInt(command, "SLURM_ARRAY_TASK_COUNT", 1, kMaxShards);
    if (!count) Fail(command + ": SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not; give --shard I/N");
    const long long min = EnvInt(command, "SLURM_ARRAY_TASK_MIN", 0, 1LL << 31).value_or(0);
    const long long step = EnvInt(command, "SLURM_ARRAY_TASK_STEP", 1, 1LL << 31).value_or(1);
    const long long offset = *id - min;
    if (offset < 0 || offset % step != 0 || offset / step >= *count)
      Fail(command + ": SLURM_ARRAY_TASK_ID " + std::to_string(*id) + " is not task (ID - MIN) / STEP of a contiguous " +
           "array (MIN " + std::to_string(min) + ", STEP " + std::to_string(step) + ", COUNT " +
           std::to_string(*count) + "); use --array=0-" + std::to_string(*count - 1) + " or give --shard I/N");
    ShardSpec s{static_cast<int>(offset / step), static_cast<int>(*count), "SLURM_ARRAY_TASK_ID"};
    CheckCount(command, s, count_flag);
    return s;
  }
  if (const auto index = EnvInt(command, "JOB_COMPLETION_INDEX", 0, kMaxShards - 1)) {
    std::optional<long long> count;
    std::string from = "--shard-count";
    if (count_flag) count = *count_flag;
    else if ((count = EnvInt(command, "MOGRAPH_SHARD_COUNT", 1, kMaxShards))) from = "MOGRAPH_SHARD_COUNT";
    if (!count)
      Fail(command + ": JOB_COMPLETION_INDEX is set but the shard count is not: give --shard-count N (the Job's "
           "completions) or set MOGRAPH_SHARD_COUNT");
    if (*index >= *count)
      Fail(command + ": JOB_COMPLETION_INDEX " + std::to_string(*index) + " is not below the shard count " +
           std::to_string(*count) + " (" + from + ")");
    return ShardSpec{static_cast<int>(*index), static_cast<int>(*count), "JOB_COMPLETION_INDEX"};
  }
  if (count_flag && *count_flag != 1)
    Fail(command + ": --shard-count " + std::to_string(*count_flag) +
         " needs a shard index: --shard I/N, a Slurm array or JOB_COMPLETION_INDEX");
  return ShardSpec{};
}

int UsableCores() {
  int n = 0;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) == 0) n = CPU_COUNT(&set);
  if (n <= 0) n = static_cast<int>(std::thread::hardware_concurrency());
  if (n <= 0) n = 1;
  // The process's own cgroup first (0::/path in /proc/self/cgroup), then the root.
  std::optional<int> quota;
  std::ifstream cg("/proc/self/cgroup");
  for (std::string line; std::getline(cg, line);)
    if (line.rfind("0::", 0) == 0) quota = CgroupQuota("/sys/fs/cgroup" + line.substr(3) + "/cpu.max");
  if (!quota) quota = CgroupQuota("/sys/fs/cgroup/cpu.max");
  if (quota) n = std::min(n, *quota);
  if (const auto s = Env("SLURM_CPUS_PER_TASK"))
    if (const auto c = ParseInt(*s, 1, 1 << 20)) n = std::min<int>(n, static_cast<int>(*c));
  return std::max(n, 1);
}

}  // namespace mg::cli
