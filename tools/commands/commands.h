// @brief The volshadow subcommands, one file each in tools/commands/: each add function
// registers its command on the tool's app (flags, help) and returns it with its run. The exit
// codes are the tool's one scheme (tools/cli/exit_codes.h).
#pragma once

#include <CLI/CLI.hpp>

#include "cli/command.h"

namespace vs::cli {

Command addRenderCommand(CLI::App& parent);           // render: a scene to EXR and/or PNG
Command addPlanCommand(CLI::App& parent);             // plan: the render plan, no frame
Command addFogVdbCommand(CLI::App& parent);           // fog-vdb: the procedural fog as a .vdb
Command addSheetCommand(CLI::App& parent);            // sheet: every technique beside the exact
Command addParityCommand(CLI::App& parent);           // parity: CPU against GPU per pixel
Command addBenchGpuCommand(CLI::App& parent);         // bench-gpu: GPU and CPU ms per frame
Command addShadersCommand(CLI::App& parent);          // shaders: every variant's expanded stages
Command addInfoCommand(CLI::App& parent);             // info: the resolved scene
Command addScenesCommand(CLI::App& parent);           // scenes: the built-in scenes
Command addTechniquesCommand(CLI::App& parent);       // techniques: the technique table
Command addDecomposeCommand(CLI::App& parent);        // decompose: a technique's error parts
Command addDsmErrorCommand(CLI::App& parent);         // dsm-error: the deep shadow map's error
Command addDemoCommand(CLI::App& parent);             // demo: every built-in, with timings
Command addBenchCommand(CLI::App& parent);            // bench: ms per frame of one scene
Command addBenchTechniquesCommand(CLI::App& parent);  // bench-techniques: per technique, RC
Command addStressCommand(CLI::App& parent);           // stress: the stiff and extreme suite
Command addSweepCommand(CLI::App& parent);            // sweep: error against run time

}  // namespace vs::cli
