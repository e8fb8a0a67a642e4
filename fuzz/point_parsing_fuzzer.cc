// libFuzzer target: the MLLM answer parsers of common/pointing/point_parsing.h. Every input is
// parsed as an answer in each point format; an accepted answer must give finite points in the
// unit square (the wire convention), and the format-specific parser must agree with ParsePoints.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "common/pointing/point_parsing.h"
#include "fuzz/fuzz_check.h"

namespace {

using p2a::PointFormat;

// The size a Qwen2.5-VL model saw of a 640x480 image (its processor's resize).
constexpr p2a::ImageSize kModelImage{644, 476};

absl::StatusOr<std::vector<Eigen::Vector2d>> ParseDirectly(std::string_view text,
                                                           PointFormat format) {
  switch (format) {
    case PointFormat::kMolmo:
      return p2a::ParseMolmoPoints(text);
    case PointFormat::kMolmo2:
      return p2a::ParseMolmo2Points(text);
    case PointFormat::kRoboPoint:
      return p2a::ParseRoboPointPoints(text);
    case PointFormat::kGemini:
      return p2a::ParseGeminiPoints(text);
    case PointFormat::kQwen25Vl:
      return p2a::ParseQwen25VlPoints(text, kModelImage);
  }
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  for (const PointFormat format :
       {PointFormat::kMolmo, PointFormat::kMolmo2, PointFormat::kRoboPoint, PointFormat::kGemini,
        PointFormat::kQwen25Vl}) {
    const std::string name(p2a::PointFormatName(format));
    const absl::StatusOr<std::vector<Eigen::Vector2d>> points =
        p2a::ParsePoints(text, format, kModelImage);
    const absl::StatusOr<std::vector<Eigen::Vector2d>> direct = ParseDirectly(text, format);
    P2A_FUZZ_CHECK(points.ok() == direct.ok(), name);
    if (!points.ok()) {
      // Errors are for people: they must say something.
      P2A_FUZZ_CHECK(points.status().code() == absl::StatusCode::kInvalidArgument, name);
      P2A_FUZZ_CHECK(!points.status().message().empty(), name);
      continue;
    }
    P2A_FUZZ_CHECK(*points == *direct, name);
    for (const Eigen::Vector2d& p : *points) {
      P2A_FUZZ_CHECK(std::isfinite(p.x()) && std::isfinite(p.y()), name);
      P2A_FUZZ_CHECK(p.x() >= 0 && p.x() <= 1 && p.y() >= 0 && p.y() <= 1, name);
    }
  }
  // Molmo answers without a point tag are answers without points (the model said so in prose).
  if (text.find("<point") == std::string_view::npos) {
    for (const PointFormat format : {PointFormat::kMolmo, PointFormat::kMolmo2}) {
      const absl::StatusOr<std::vector<Eigen::Vector2d>> points = p2a::ParsePoints(text, format);
      P2A_FUZZ_CHECK(points.ok() && points->empty(), p2a::PointFormatName(format));
    }
  }
  // A format name is accepted only as itself.
  if (const absl::StatusOr<PointFormat> format = p2a::PointFormatFromName(text); format.ok()) {
    P2A_FUZZ_CHECK(p2a::PointFormatName(*format) == text, "PointFormatFromName");
  }
  return 0;
}
