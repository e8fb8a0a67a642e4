// `p2a dataset ...`: inspect, check and convert posed capture folders.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/io/dataset.h"
#include "common/util/arg_parser.h"

namespace p2a::cli {

// Runs `p2a dataset <verb> ...`; returns the process exit code.
int RunDatasetCommand(const std::vector<std::string>& args);

// The options that say how to open a capture folder (--format, --split, --skip-missing), shared
// by every command that reads one.
void AddDatasetOpenOptions(ArgParser* parser);
absl::StatusOr<Dataset> OpenDatasetFromArgs(const ArgParser& parser, const std::string& dir);

}  // namespace p2a::cli
