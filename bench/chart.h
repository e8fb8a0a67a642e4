// Small PNG charts drawn with OpenCV, for bench/RESULTS.md: grouped bars and line plots.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"

namespace p2a::bench {

struct Series {
  std::string name;
  std::vector<double> values;  // one per group (bars) or per x (lines)
};

// Bars grouped by `groups`, one colour per series, y from 0 to y_max.
absl::Status WriteBarChart(const std::string& path, const std::string& title,
                           const std::vector<std::string>& groups,
                           const std::vector<Series>& series, double y_max,
                           const std::string& y_label);

// One line per series over the x values, y from 0 to y_max.
absl::Status WriteLineChart(const std::string& path, const std::string& title,
                            const std::vector<double>& x, const std::string& x_label,
                            const std::vector<Series>& series, double y_max,
                            const std::string& y_label);

}  // namespace p2a::bench
