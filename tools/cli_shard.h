// Splitting work across machines and cores, shared by `mograph batch` and the
// sharded `mograph build`: which shard this process is (from --shard I/N or the
// scheduler's environment) and how many threads it may use.
#pragma once

#include <optional>
#include <string>

namespace mg::cli {

// Shard `index` of `count` (0 <= index < count); `source` says where it came from,
// for messages ("--shard", "SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX", "default").
struct ShardSpec {
  int index = 0;
  int count = 1;
  std::string source = "default";
  std::string ToString() const { return std::to_string(index) + "/" + std::to_string(count); }
};

// The shard of this process, in this order:
//   1. `flag` ("I/N", e.g. "3/8") when given;
//   2. a Slurm job array: I = (SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN) /
//      SLURM_ARRAY_TASK_STEP (MIN 0 and STEP 1 when unset), N = SLURM_ARRAY_TASK_COUNT,
//      so `--array=0-7` and `--array=1-8` both give shards 0..7 of 8;
//   3. a Kubernetes Indexed Job: I = JOB_COMPLETION_INDEX, N = `count_flag` or else
//      the environment variable MOGRAPH_SHARD_COUNT (required: the Job's completions
//      are not visible inside the pod);
//   4. 0/1.
// `count_flag`, when given with 1. or 2., must agree with their N. Errors (Fail) name
// the flag or variable and the value: "--shard: expected I/N with 0 <= I < N, got '4/4'".
// `command` prefixes messages ("batch", "build").
ShardSpec ResolveShard(const std::string& command, const std::optional<std::string>& flag,
                       const std::optional<int>& count_flag);

// Parses "I/N"; nullopt unless both are decimal integers with 0 <= I < N <= 1,000,000.
std::optional<ShardSpec> ParseShard(const std::string& text);

// Cores this process may use: the CPU affinity mask, lowered to the cgroup's CPU
// quota (cgroup v2 cpu.max, which is how Kubernetes applies a CPU limit) and to
// SLURM_CPUS_PER_TASK when set. At least 1.
int UsableCores();

}  // namespace mg::cli
