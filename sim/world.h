// The simulated world a benchmark runs in, and what it makes harder than the scene files say: a
// table at an unknown height and tilt (the scene moved with it, the workspace a loose box).
#pragma once

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "sim/scenario.h"

namespace p2a::sim {

// Per scene and seed, the table top (with everything on it) moved to a random height and tilted
// in a random direction, about the table top's centre.
struct SupportRandomization {
  bool enabled = false;
  double max_height_m = 0.05;  // the top lands uniformly in [-max, +max] of its file height
  double max_tilt_deg = 2.0;   // tilt uniform in [0, max] about a uniformly random axis
  // The workspace box grows by this much above and below (and 2 cm sideways), so that it stays
  // a loose box around the moved scene rather than a tight one whose floor is the table.
  double workspace_margin_m = 0.06;
  uint64_t seed = 0;
  std::string Describe() const;
};

// The scenario with its table, objects and task points moved as one rigid body (the scene name
// kept, so the same randomisation applied elsewhere gives the same scene). Disabled: a copy.
absl::StatusOr<Scenario> RandomizeSupport(const Scenario& scenario,
                                          const SupportRandomization& options);

}  // namespace p2a::sim
