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
  // Molmo2: `<points alt=".." coords="1 1 098 629 2 950 720">..</points>` (or a `<point>` tag),
  // often inside prose ("Counting the <points ...>..</points> shows a total of 2."): an image
  // index, then triplets (point index, x, y) in 0-1000, written with 3 or 4 digits; groups for
  // several images are separated by ';' or a tab (also ':' or ','). Text without any point tag is
  // an answer without points ("There are none.").
  kMolmo2,
  // RoboPoint: a list of tuples `[(0.51, 0.35), (0.6, 0.4)]` in 0-1.
  kRoboPoint,
  // Gemini: JSON `[{"point": [y, x], "label": ".."}]`, y first, in 0-1000, possibly inside a
  // ```json fence.
  kGemini,
  // Qwen2.5-VL: JSON `[{"point_2d": [x, y], "label": ".."}]`, x first, in pixels of the image as
  // the model saw it (its processor resizes what it is sent: see Qwen25VlInputSize), possibly
  // inside a ```json fence. Parsing needs that size.
  kQwen25Vl,
};

// An image's size in pixels; 0 x 0 where it is not known.
struct ImageSize {
  int width = 0;
  int height = 0;
};

// "molmo", "molmo2", "robopoint", "gemini", "qwen2.5-vl".
std::string_view PointFormatName(PointFormat format);
std::vector<std::string> PointFormatNames();
// The format of a name of PointFormatName; errors list the names.
absl::StatusOr<PointFormat> PointFormatFromName(std::string_view name);

// `model_image`: the size of the image in whose pixels the model answers (Qwen25VlInputSize of
// the image sent), which only formats in pixels need; without it they are an error.
absl::StatusOr<std::vector<Eigen::Vector2d>> ParsePoints(std::string_view text, PointFormat format,
                                                         ImageSize model_image = {});

absl::StatusOr<std::vector<Eigen::Vector2d>> ParseMolmoPoints(std::string_view text);
absl::StatusOr<std::vector<Eigen::Vector2d>> ParseMolmo2Points(std::string_view text);
absl::StatusOr<std::vector<Eigen::Vector2d>> ParseRoboPointPoints(std::string_view text);
absl::StatusOr<std::vector<Eigen::Vector2d>> ParseGeminiPoints(std::string_view text);
// `model_image`: the size the model saw (Qwen25VlInputSize), which normalises its pixels.
absl::StatusOr<std::vector<Eigen::Vector2d>> ParseQwen25VlPoints(std::string_view text,
                                                                 ImageSize model_image);

// The size Qwen2.5-VL's image processor (the default one of its Hugging Face checkpoints, which
// vLLM uses) resizes an image of `sent` pixels to before the model sees it, and so the frame of
// its pixel answers: each side rounded to a multiple of 28, the area kept within [3136,
// 12845056] pixels (aspect ratio kept). A host started with other min_pixels / max_pixels
// resizes differently where an image is outside them.
ImageSize Qwen25VlInputSize(ImageSize sent);

}  // namespace p2a
