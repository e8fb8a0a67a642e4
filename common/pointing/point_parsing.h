// Parsers of the answers pointing MLLMs write, to normalised image points ([0, 1], x right, y
// down: the wire convention). One function per format, each pure; errors say what in the text is
// wrong and quote it. An answer that is well formed but holds no point ("There are none.", "[]")
// gives an empty list: the model says the target is not in the image.
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace p2a {

enum class PointFormat {
  // Molmo v1: `<point x="61.5" y="47.7" alt="..">..</point>` or
  // `<points x1="10" y1="20" x2="30" y2="40" alt="..">..</points>`, percent of the image (0-100).
  // Text without any point tag is an answer without points (Molmo says so in prose).
  kMolmo,
  // Molmo2: `<points coords="1 1 900 700 2 950 720">..</points>`: an image index, then triplets
  // (point index, x, y) in 0-1000; groups for several images are separated by ';'.
  kMolmo2,
  // RoboPoint: a list of tuples `[(0.51, 0.35), (0.6, 0.4)]` in 0-1.
  kRoboPoint,
  // Gemini: JSON `[{"point": [y, x], "label": ".."}]`, y first, in 0-1000, possibly inside a
  // ```json fence.
  kGemini,
};

// "molmo", "molmo2", "robopoint", "gemini".
std::string_view PointFormatName(PointFormat format);
std::vector<std::string> PointFormatNames();
// The format of a name of PointFormatName; errors list the names.
absl::StatusOr<PointFormat> PointFormatFromName(std::string_view name);

absl::StatusOr<std::vector<Eigen::Vector2d>> ParsePoints(std::string_view text, PointFormat format);

absl::StatusOr<std::vector<Eigen::Vector2d>> ParseMolmoPoints(std::string_view text);
absl::StatusOr<std::vector<Eigen::Vector2d>> ParseMolmo2Points(std::string_view text);
absl::StatusOr<std::vector<Eigen::Vector2d>> ParseRoboPointPoints(std::string_view text);
absl::StatusOr<std::vector<Eigen::Vector2d>> ParseGeminiPoints(std::string_view text);

}  // namespace p2a
