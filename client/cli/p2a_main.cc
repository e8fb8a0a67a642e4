// p2a: the Point2Act command line.
#include <cstdio>
#include <string>
#include <vector>

#include "client/cli/dataset_commands.h"
#include "client/cli/ground_command.h"
#include "common/util/logging.h"

namespace {

constexpr char kUsage[] =
    "usage: p2a COMMAND ...\n\n"
    "commands:\n"
    "  ground    ground prompts in a capture folder on a grounding server, or run a task on a\n"
    "            robot agent, with progress; writes the result, cloud and contact sheet\n"
    "            (p2a ground --help)\n"
    "  dataset   inspect, check and convert posed capture folders (p2a dataset --help)\n\n"
    "Environment: P2A_LOG_LEVEL=trace|debug|info|warn|error (default info).\n";

}  // namespace

int main(int argc, char** argv) {
  p2a::InitLogging();
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    std::printf("%s", kUsage);
    return args.empty() ? 2 : 0;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "ground") return p2a::cli::RunGroundCommand(rest);
  if (args[0] == "dataset") return p2a::cli::RunDatasetCommand(rest);
  std::fprintf(stderr, "error: unknown command '%s'\n\n%s", args[0].c_str(), kUsage);
  return 2;
}
