// `p2a dataset ...`: inspect, check and convert posed capture folders.
#pragma once

#include <string>
#include <vector>

namespace p2a::cli {

// Runs `p2a dataset <verb> ...`; returns the process exit code.
int RunDatasetCommand(const std::vector<std::string>& args);

}  // namespace p2a::cli
