// Where tests find the real captures of ../shared/data.
#pragma once

#include <filesystem>
#include <optional>
#include <string_view>

namespace p2a::testing {

// $P2A_DATA_DIR if set, else the ../shared/data beside the source tree; nullopt if absent.
std::optional<std::filesystem::path> DataDir();

// DataDir()/relative if it exists, else nullopt.
std::optional<std::filesystem::path> DataPath(std::string_view relative);

}  // namespace p2a::testing

// Skips the current test with a message when a data folder is absent.
#define P2A_REQUIRE_DATA(var, relative)                                                          \
  const std::optional<std::filesystem::path> var##_opt = ::p2a::testing::DataPath(relative);     \
  if (!var##_opt) GTEST_SKIP() << "real data " << (relative) << " not found (set P2A_DATA_DIR)"; \
  const std::filesystem::path& var = *var##_opt
