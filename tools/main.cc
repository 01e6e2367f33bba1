// mograph: the command-line entry point (subcommands are added by cli_*.cc).
#include <cstdio>

int main() {
  std::puts("mograph: under construction");
  return 0;
}
