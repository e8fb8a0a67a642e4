// The scenario JSON files of sim/scenarios/, compiled into the library (see embed_files.cmake).
#pragma once

#include <string_view>
#include <vector>

namespace p2a::sim::internal {

struct EmbeddedFile {
  std::string_view name;  // file name without ".json"
  std::string_view contents;
};

const std::vector<EmbeddedFile>& EmbeddedScenarioFiles();

}  // namespace p2a::sim::internal
