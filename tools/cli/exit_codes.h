// The exit codes of every volshadow command, one scheme (README, "The command-line tool").
#pragma once

namespace vs::exit_code {

constexpr int kOk = 0;
constexpr int kBadInput = 1;         // a scene, data file, flag value or output path at fault
constexpr int kUsage = 2;            // the command line itself (unknown option, missing argument)
constexpr int kInternal = 3;         // a bug or a resource failure the input does not explain
constexpr int kGpuFailed = 4;        // no GL context, a shader that does not compile or link
constexpr int kImagesDiffer = 5;     // parity: CPU and GPU images out of tolerance
constexpr int kReferenceFailed = 6;  // parity: the CPU reference failed while rendering
constexpr int kInvariantFailed = 7;  // stress: an invariant of the suite does not hold

}  // namespace vs::exit_code
