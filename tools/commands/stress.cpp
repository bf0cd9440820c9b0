// `volshadow stress`: the stiff and extreme suite, every technique and mode against its
// invariants (tools/stress/). Exit 0 when every invariant holds, 7 when one fails (the table
// says which).
#include "stress.h"

#include <unistd.h>

#include <cstdio>
#include <memory>

#include "cli/exit_codes.h"
#include "cli/scene_options.h"
#include "commands/commands.h"

namespace vs::cli {
namespace {

constexpr double kMaxBudgetMs = 3.6e6;  // an hour

struct StressArgs {
  SceneOptions options;  // --threads and --json: the suite builds its own scenes
  stress::Options stress;
};

int runStress(const StressArgs& args) {
  stress::Options options = args.stress;
  options.threads = args.options.threads;
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  stress::Report report = stress::runStress(options, [&](const stress::Row& r) {
    if (tty)
      std::fprintf(stderr, "\r\033[K%s %s %s: %s", r.caseName.c_str(), r.technique.c_str(),
                   r.mode.c_str(), r.pass() ? "pass" : "FAIL");
  });
  if (tty) std::fprintf(stderr, "\r\033[K");
  if (args.options.asJson) {
    std::printf("%s\n", stress::reportJson(report).dump(2).c_str());
  } else {
    std::printf("%s\n%s", stress::formatTable(report).c_str(),
                stress::formatSummary(report).c_str());
  }
  return report.failures() == 0 ? exit_code::kOk : exit_code::kInvariantFailed;
}

}  // namespace

Command addStressCommand(CLI::App& parent) {
  auto args = std::make_shared<StressArgs>();
  CLI::App* app = parent.add_subcommand(
      "stress", "the stiff and extreme suite: every technique and mode against invariants");
  app->add_flag("--quick", args->stress.quick, "the quick subset (seconds)");
  app->add_option("--only", args->stress.only, "only cases and studies whose name has this");
  args->options.addThreads(*app);
  app->add_option("--budget-ms", args->stress.runBudgetMs, "time limit of one render")
      ->check(CLI::Range(1.0, kMaxBudgetMs))
      ->capture_default_str();
  args->options.addJson(*app, "print the rows and their checks as JSON");
  return {app, [args] { return runStress(*args); }, {}};
}

}  // namespace vs::cli
