#include "common/testing/test_data.h"

#include <cstdlib>

namespace p2a::testing {

std::optional<std::filesystem::path> DataDir() {
  const char* env = std::getenv("P2A_DATA_DIR");
  const std::filesystem::path dir = env && *env ? env : P2A_DEFAULT_DATA_DIR;
  if (!std::filesystem::is_directory(dir)) return std::nullopt;
  return dir;
}

std::optional<std::filesystem::path> DataPath(std::string_view relative) {
  const std::optional<std::filesystem::path> dir = DataDir();
  if (!dir) return std::nullopt;
  std::filesystem::path path = *dir / relative;
  if (!std::filesystem::exists(path)) return std::nullopt;
  return path;
}

}  // namespace p2a::testing
