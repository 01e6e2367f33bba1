// The `mograph` command line: one CLI::App with a subcommand per job. Each
// subcommand is registered by one Add*Command function, defined in its own
// tools/cli_<name>.cc and called from tools/main.cc. To add a command:
//   1. declare `void AddFooCommand(CLI::App& app);` below,
//   2. define it in tools/cli_foo.cc (CMake picks up tools/*.cc by itself): create the
//      subcommand with app.add_subcommand("foo", "one-line help"), add options, and set
//      ->callback([...] { ...; SetExitCode(0); }); report failures with
//      Fail("message") or Check(status) / Unwrap(result) from tools/cli_util.h,
//   3. add the line `mg::cli::AddFooCommand(app);` to main.cc.
// Every command gets --help from CLI11; every failure ends as one line
// "mograph: error: <message>" on stderr and a non-zero exit status.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace mg::cli {

void AddInfoCommand(CLI::App& app);      // mograph info FILE [--json]
void AddConvertCommand(CLI::App& app);   // mograph convert IN.bvh OUT.bvh [--fps F] [--trim] [--relayout KIND,...]
void AddGenerateCommand(CLI::App& app);  // mograph generate --out DIR [--fps F]
void AddServeCommand(CLI::App& app);     // mograph serve [--host H] [--port P] [--data-dir DIR] [--bvh DIR] [--token T] ...
void AddBuildCommand(CLI::App& app);     // mograph build [--bvh DIR_OR_FILES...] --out GRAPH [...]; info for .graph
void AddSynthCommand(CLI::App& app);     // mograph synth --graph GRAPH --path PATH.json --out OUT.bvh [--report R.json] ...
void AddBatchCommand(CLI::App& app);     // mograph batch --graph GRAPH --jobs JOBS.jsonl --out DIR [--shard I/N] ...

// `mograph info FILE` decides what FILE is from its content, never its name: BVH text
// (built in: the first word is HIERARCHY) or a format registered here, recognised by
// `looks_like` from the file's first bytes (at most kInfoSniffBytes; e.g. the graph
// file's magic). Formats register from their Add*Command function (so before parsing).
// The handler prints the description (as one JSON object when json is true) and returns
// the exit status; it may also call Fail(). Registering a name again replaces it.
constexpr size_t kInfoSniffBytes = 64;
using InfoHandler = std::function<int(const std::string& path, bool json)>;
using InfoSniffer = std::function<bool(std::string_view first_bytes)>;
void RegisterInfoHandler(std::string format_name, InfoSniffer looks_like, InfoHandler handler);
std::vector<std::string> InfoFormats();  // registered format names, sorted ("BVH" not included)

}  // namespace mg::cli
