// Small helpers shared by the benchmarks: argument handling, the machine's description, peak
// memory and JSON output.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "common/util/arg_parser.h"

namespace p2a::bench {

// Peak resident memory of this process so far, in MiB.
double PeakRssMib();

// "N cores, CPU model" of this machine.
std::string MachineDescription();

absl::Status WriteText(const std::string& path, const std::string& text);

}  // namespace p2a::bench
