#include "common/util/logging.h"

#include <cstdlib>
#include <string>

namespace p2a {

void InitLogging() {
  spdlog::set_pattern("%Y-%m-%d %H:%M:%S.%e %^%l%$ %v");
  const char* level = std::getenv("P2A_LOG_LEVEL");
  spdlog::set_level(level ? spdlog::level::from_str(level) : spdlog::level::info);
}

}  // namespace p2a
