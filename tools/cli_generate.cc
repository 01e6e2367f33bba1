// mograph generate --out DIR [--fps F]: writes the built-in procedural locomotion
// set (core/locomotion_generator.h) as BVH files, one per clip.
#include <filesystem>
#include <fmt/format.h>
#include <iostream>
#include <memory>
#include <system_error>

#include "core/bvh_writer.h"
#include "core/locomotion_generator.h"
#include "tools/cli.h"
#include "tools/cli_util.h"

namespace mg::cli {
namespace {

struct GenerateArgs {
  std::string out;
  double fps = 30;
};

void GenerateMain(const GenerateArgs& a) {
  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  if (ec) Fail("generate: cannot create directory " + a.out + ": " + ec.message());
  core::LocomotionOptions options;
  options.fps = a.fps;
  const std::vector<core::Motion> set = core::GenerateLocomotionSet(options);
  for (const core::Motion& m : set) {
    const std::filesystem::path path = std::filesystem::path(a.out) / (m.name() + ".bvh");
    Check(core::WriteBvhFile(m, path));
    std::cout << fmt::format("{}  {} frames at {:.6g} fps, {:.2f} s\n", path.string(), m.num_frames(), m.fps(),
                        m.duration());
  }
  Progress(fmt::format("wrote {} clips to {} (centimetres, Y up)", set.size(), a.out));
}

}  // namespace

void AddGenerateCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "generate", "Write the built-in procedural walking set (straight, turning 15/30/60 deg/s, start/stop) as BVH files");
  auto a = std::make_shared<GenerateArgs>();
  cmd->add_option("--out", a->out, "Output directory (created if missing)")->required();
  cmd->add_option("--fps", a->fps, "Frame rate of the clips (Hz)")->check(PositiveNumber())->capture_default_str();
  cmd->callback([a] {
    GenerateMain(*a);
    SetExitCode(0);
  });
}

}  // namespace mg::cli
