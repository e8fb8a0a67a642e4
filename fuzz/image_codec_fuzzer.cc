// libFuzzer target: image and depth decoding (common/io/image_codec.h). Every input is decoded as
// a colour image and as a depth PNG. A decoded colour image must be CV_8UC3 and a depth image
// CV_32FC1 of finite, non-negative metres within the 16-bit range, both of the size their header
// declares and within the size limit; small ones must survive an encode/decode round trip (PNG
// is lossless).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "absl/strings/str_format.h"
#include "common/io/image_codec.h"
#include "fuzz/fuzz_check.h"

namespace {

// Round trips cost an encode and a decode: only for images small enough to keep the fuzzer fast.
constexpr int kMaxRoundTripPixels = 64 * 64;
// Below the decoders' default, so that large declared sizes cost the fuzzer little time.
constexpr int kMaxSide = 2048;

std::string Describe(const cv::Mat& m) {
  return absl::StrFormat("%dx%d type %d", m.cols, m.rows, m.type());
}

// A decoded image has the size its header declares, within the limit.
void CheckSize(std::string_view bytes, const cv::Mat& image) {
  const std::optional<std::pair<int, int>> declared = p2a::ImageSizeFromHeader(bytes);
  P2A_FUZZ_CHECK(declared && declared->first == image.cols && declared->second == image.rows,
                 Describe(image));
  P2A_FUZZ_CHECK(
      image.rows > 0 && image.cols > 0 && image.rows <= kMaxSide && image.cols <= kMaxSide,
      Describe(image));
}

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

void CheckColor(std::string_view bytes) {
  const absl::StatusOr<cv::Mat> image = p2a::DecodeColor(bytes, kMaxSide);
  if (!image.ok()) {
    P2A_FUZZ_CHECK(image.status().code() == absl::StatusCode::kInvalidArgument,
                   image.status().ToString());
    return;
  }
  P2A_FUZZ_CHECK(image->type() == CV_8UC3, Describe(*image));
  CheckSize(bytes, *image);
  if (image->total() > kMaxRoundTripPixels) return;
  const absl::StatusOr<std::string> png = p2a::EncodeColor(*image, p2a::ImageFormat::kPng);
  P2A_FUZZ_CHECK(png.ok(), png.status().ToString());
  const absl::StatusOr<cv::Mat> again = p2a::DecodeColor(*png);
  P2A_FUZZ_CHECK(again.ok() && SameBytes(*image, *again), "colour PNG round trip");
}

void CheckDepth(std::string_view bytes) {
  constexpr double kMetresPerUnit = 1e-3;
  const absl::StatusOr<cv::Mat> depth = p2a::DecodeDepthPng(bytes, kMetresPerUnit, kMaxSide);
  if (!depth.ok()) {
    P2A_FUZZ_CHECK(depth.status().code() == absl::StatusCode::kInvalidArgument,
                   depth.status().ToString());
    return;
  }
  P2A_FUZZ_CHECK(depth->type() == CV_32FC1, Describe(*depth));
  CheckSize(bytes, *depth);
  // 65535 is invalid (0), so the deepest measurement is 65534 units.
  const float max_m = static_cast<float>(65534 * kMetresPerUnit);
  depth->forEach<float>([&](const float& d, const int*) {
    P2A_FUZZ_CHECK(std::isfinite(d) && d >= 0 && d <= max_m, absl::StrFormat("depth %g", d));
  });
  if (depth->total() > kMaxRoundTripPixels) return;
  const absl::StatusOr<std::string> png = p2a::EncodeDepthPng(*depth, kMetresPerUnit);
  P2A_FUZZ_CHECK(png.ok(), png.status().ToString());
  const absl::StatusOr<cv::Mat> again = p2a::DecodeDepthPng(*png, kMetresPerUnit);
  P2A_FUZZ_CHECK(again.ok() && SameBytes(*depth, *again), "depth PNG round trip");
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  // One thread: a fuzzing job is one core, and OpenCV's pool would take them all.
  cv::setNumThreads(0);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  CheckColor(bytes);
  CheckDepth(bytes);
  return 0;
}
