// `p2a ground`: ground a recorded data set folder on a grounding server (--server), or run a task
// on a robot agent (--agent), with progress on stderr, the answers and ranked grasps on stdout,
// and result.json, cloud.ply and contact_sheet.png written to --out.
#pragma once

#include <string>
#include <vector>

namespace p2a::cli {

// Runs `p2a ground ...` (args without "p2a ground"); returns the exit code: 0 done, 1 failed
// (the reason on stderr, naming the option, path or field), 2 arguments that do not parse.
int RunGroundCommand(const std::vector<std::string>& args);

}  // namespace p2a::cli
