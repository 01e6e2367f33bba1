// mograph: the command-line entry point. Each subcommand is registered by one
// Add*Command function (declared in tools/cli.h, defined in tools/cli_<name>.cc);
// to add a command, add its line below.
#include "tools/cli.h"
#include "tools/cli_util.h"

int main(int argc, char** argv) {
  CLI::App app{"mograph: motion graphs from BVH motion capture (Kovar et al. 2002)", "mograph"};
  app.require_subcommand(1);
  mg::cli::AddInfoCommand(app);
  mg::cli::AddConvertCommand(app);
  mg::cli::AddGenerateCommand(app);
  mg::cli::AddServeCommand(app);
  mg::cli::AddBuildCommand(app);
  mg::cli::AddSynthCommand(app);
  mg::cli::AddBatchCommand(app);
  return mg::cli::Run(app, argc, argv);
}
