#include "tools/cli_util.h"

#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>

namespace mg::cli {
namespace {
int exit_code = 0;

void PrintError(const std::string& message) { std::fprintf(stderr, "mograph: error: %s\n", OneLine(message).c_str()); }
}  // namespace

void Fail(const std::string& message) { throw CliFailure(message); }

void SetExitCode(int code) { exit_code = code; }

std::string OneLine(const std::string& message) {
  std::string out;
  bool blank = false;
  for (char c : message) {
    const bool is_blank = c == '\n' || c == '\r' || c == '\t' || c == ' ';
    if (is_blank) {
      blank = !out.empty();
      continue;
    }
    if (blank) out += ' ';
    blank = false;
    out += c;
  }
  return out;
}

CLI::Validator PositiveNumber() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        if (const auto v = ParseWhole<double>(text); v && std::isfinite(*v) && *v > 0) return {};
        return "must be a positive number, got '" + text + "'";
      },
      "POSITIVE");
}

int Run(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --help-all, --version
    PrintError(std::string(e.what()) + " (see 'mograph --help')");
    return 2;
  } catch (const CliFailure& e) {
    PrintError(e.what());
    return 1;
  } catch (const std::exception& e) {
    PrintError(std::string("internal error: ") + e.what());
    return 1;
  }
  return exit_code;
}

void Progress(const std::string& line) {
  std::fprintf(stderr, "mograph: %s\n", line.c_str());
  std::fflush(stderr);
}

void PrintJson(const nlohmann::json& value) {
  std::cout << value.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
  std::cout.flush();
}

}  // namespace mg::cli
