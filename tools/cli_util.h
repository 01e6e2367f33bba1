// Shared helpers of the `mograph` subcommands: failing with one error line,
// unwrapping Result/Status, progress lines, JSON output, the exit status.
#pragma once

#include <CLI/CLI.hpp>
#include <charconv>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>

#include "core/result.h"

namespace mg::cli {

// Thrown by Fail(); Run() prints "mograph: error: <what>" and exits with status 1.
class CliFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

[[noreturn]] void Fail(const std::string& message);
inline void Check(const Status& status) {
  if (!status.ok()) Fail(status.error().message);
}
template <class T>
T Unwrap(Result<T> result) {
  if (!result.ok()) Fail(result.error().message);
  return std::move(result).value();
}

// The status main() returns after a successful parse (commands set it; default 0).
void SetExitCode(int code);

// Parses argv and runs the chosen subcommand's callback. --help / --version print
// and return 0; any parse error or failure prints one line
// "mograph: error: <message>" to stderr and returns 1 (2 for usage errors).
int Run(CLI::App& app, int argc, char** argv);

// One progress/status line on stderr ("mograph: <line>"), so stdout stays clean
// for results (text or JSON).
void Progress(const std::string& line);

// A JSON document on stdout, indented by 2, newline-terminated.
void PrintJson(const nlohmann::json& value);

// The whole of `text` as a T (double or an integer) via std::from_chars: no leading
// spaces, no '+', nothing after the number; nullopt otherwise (also when out of T's
// range). A double may be inf or nan: callers that need a finite one check.
template <class T>
std::optional<T> ParseWhole(std::string_view text) {
  T v{};
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return v;
}

// CLI11 check: a finite number > 0 ("must be a positive number, got '0'").
CLI::Validator PositiveNumber();

// One-line version of a message (newlines and runs of blanks become one space).
std::string OneLine(const std::string& message);

}  // namespace mg::cli
