// @brief A volshadow subcommand as its add function registers it, and the one scheme that turns
// the errors of any command's run into a message on stderr and an exit code (exit_codes.h).
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace vs::cli {

struct Command {
  CLI::App* app = nullptr;   // the subcommand; parsed() says whether it runs
  std::function<int()> run;  // its work once parsed; returns the exit code
  // The scene an InputError that names no file belongs to (code below the scene loader knows
  // the field, not the file); unset: such an error names "<input>".
  std::function<std::string()> errorScene;
};

// Runs the command: GpuError exits 4, InputError 1, any other exception 3, each with one line
// on stderr; otherwise the run's own exit code.
int runCommand(const Command& command);

}  // namespace vs::cli
