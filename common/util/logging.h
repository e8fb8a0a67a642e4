// Process-wide logging through spdlog. Call InitLogging() once in main(); the level comes from
// $P2A_LOG_LEVEL (trace, debug, info, warn, error, off), default info.
#pragma once

#include <spdlog/spdlog.h>

namespace p2a {

void InitLogging();

}  // namespace p2a
