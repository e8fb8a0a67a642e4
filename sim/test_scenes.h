// Small hand-made scenes for the simulator's tests, as JSON like the library's files.
#pragma once

#include <string>

#include "absl/strings/str_format.h"

namespace p2a::sim::test_scenes {

// A table, a box "crate/lid" of the given size centred over (x, y) on the table, a sphere
// "ball/ball" of radius 0.04 at (0.45, -0.12) and one prompt ("lid") targeting the lid with the
// ball as its confuser. `extra_objects` is appended to the object list (start it with a comma).
inline std::string TwoObjectScenario(double x = 0.55, double y = 0.05, double size = 0.12,
                                     const std::string& extra_objects = "") {
  return absl::StrFormat(R"json({
  "scene": {
    "name": "two_objects",
    "workspace": {"min": {"x": 0.3, "y": -0.25, "z": 0}, "max": {"x": 0.8, "y": 0.25, "z": 0.3}},
    "table": {"top_center": {"x": 0.55}, "size": {"x": 1.0, "y": 0.9, "z": 0.04},
              "color": {"r": 0.7, "g": 0.5, "b": 0.3}, "texture": {"kind": "TEXTURE_KIND_WOOD"}},
    "objects": [
      {"name": "crate", "pose": {"translation": {"x": %g, "y": %g}},
       "parts": [{"name": "lid", "color": {"r": 0.2, "g": 0.3, "b": 0.8},
                  "primitives": [{"pose": {"translation": {"z": %g}},
                                  "box": {"size": {"x": %g, "y": %g, "z": %g}}}]}]},
      {"name": "ball", "pose": {"translation": {"x": 0.45, "y": -0.12}},
       "parts": [{"name": "ball", "color": {"r": 0.9, "g": 0.1, "b": 0.1},
                  "texture": {"kind": "TEXTURE_KIND_DOTS"},
                  "primitives": [{"pose": {"translation": {"z": 0.04}},
                                  "sphere": {"radius": 0.04}}]}]}%s
    ]
  },
  "prompts": [{"id": "lid", "text": "the lid of the crate",
               "category": "PROMPT_CATEGORY_PART_LEVEL",
               "targets": ["crate/lid"], "confusers": ["ball/ball"]}]
})json",
                         x, y, size / 2, size, size, size, extra_objects);
}

}  // namespace p2a::sim::test_scenes
