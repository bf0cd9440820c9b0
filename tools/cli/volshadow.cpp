// volshadow: the command-line tool. Every subcommand lives in tools/commands/; main registers
// them in the order `volshadow --help` lists them and runs the one parsed. Library errors arrive
// as exceptions and leave as one message on stderr and an exit code (command.h, exit_codes.h).
#include <CLI/CLI.hpp>
#include <vector>

#include "cli/command.h"
#include "cli/exit_codes.h"
#include "commands/commands.h"

namespace {

using AddCommand = vs::cli::Command (*)(CLI::App&);

constexpr AddCommand kCommands[] = {
    vs::cli::addRenderCommand,     vs::cli::addPlanCommand,      vs::cli::addFogVdbCommand,
    vs::cli::addSheetCommand,      vs::cli::addParityCommand,    vs::cli::addBenchGpuCommand,
    vs::cli::addShadersCommand,    vs::cli::addInfoCommand,      vs::cli::addScenesCommand,
    vs::cli::addTechniquesCommand, vs::cli::addDecomposeCommand, vs::cli::addDsmErrorCommand,
    vs::cli::addDemoCommand,       vs::cli::addBenchCommand,     vs::cli::addBenchTechniquesCommand,
    vs::cli::addStressCommand,     vs::cli::addSweepCommand,
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"volshadow: CPU reference renderer for shadows in direct volume rendering"};
  app.require_subcommand(1);
  std::vector<vs::cli::Command> commands;
  for (AddCommand add : kCommands) commands.push_back(add(app));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? vs::exit_code::kOk : vs::exit_code::kUsage;
  }
  for (const vs::cli::Command& command : commands)
    if (command.app->parsed()) return vs::cli::runCommand(command);
  return vs::exit_code::kUsage;
}
