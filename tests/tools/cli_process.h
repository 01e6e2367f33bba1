// Running the built `mograph` binary (MOGRAPH_EXE, from CMake) as a user does, for
// the CLI tests: a real process, its exit status, stdout and stderr.
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "test_data.h"

namespace mg::test {

struct Proc {
  int status = -1;  // exit status (-1: killed by a signal)
  std::string out, err;
};

// Single-quoted for /bin/sh.
inline std::string ShellQuote(const std::string& s) {
  std::string q(1, '\'');
  for (char c : s) {
    if (c == '\'') q.append("'\\''");
    else q.push_back(c);
  }
  q.push_back('\'');
  return q;
}

inline std::string SlurpFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void WriteTextFile(const std::filesystem::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

// Runs `mograph <args>` with `env` (NAME=VALUE pairs) added to a cleaned environment:
// the scheduler variables a test did not ask for (SLURM_*, JOB_COMPLETION_INDEX,
// MOGRAPH_SHARD_COUNT) are unset, so tests behave the same inside a Slurm job.
inline Proc RunMograph(const std::vector<std::string>& args,
                       const std::vector<std::pair<std::string, std::string>>& env = {}) {
  static int n = 0;
  const std::filesystem::path dir = TempDir();
  const std::string tag = "proc" + std::to_string(n++);
  const std::filesystem::path out = dir / (tag + ".out"), err = dir / (tag + ".err");
  std::string cmd =
      "unset SLURM_ARRAY_TASK_ID SLURM_ARRAY_TASK_COUNT SLURM_ARRAY_TASK_MIN SLURM_ARRAY_TASK_STEP "
      "SLURM_CPUS_PER_TASK JOB_COMPLETION_INDEX MOGRAPH_SHARD_COUNT; ";
  for (const auto& [k, v] : env) cmd.append(k).append("=").append(ShellQuote(v)).append(" ");
  cmd.append(ShellQuote(MOGRAPH_EXE));
  for (const std::string& a : args) cmd.append(" ").append(ShellQuote(a));
  cmd.append(" >").append(ShellQuote(out.string())).append(" 2>").append(ShellQuote(err.string())).append(" </dev/null");
  const int raw = std::system(cmd.c_str());
  Proc r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = SlurpFile(out);
  r.err = SlurpFile(err);
  return r;
}

}  // namespace mg::test
