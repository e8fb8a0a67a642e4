// Image encoding and decoding through OpenCV. Colour images are CV_8UC3 in OpenCV's BGR order
// everywhere in the project; depth images are CV_32FC1 metres with 0 meaning "no measurement".
// On disk and on the wire depth is 16-bit PNG in units of `metres_per_unit`, 0 and 65535 invalid.
#pragma once

#include <filesystem>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace p2a {

enum class ImageFormat { kJpeg, kPng };

// 8-bit colour (BGR, or single-channel grey) to JPEG or PNG bytes.
absl::StatusOr<std::string> EncodeColor(const cv::Mat& image, ImageFormat format,
                                        int jpeg_quality = 95);
// Width and height from a PNG's or JPEG's header, without decoding; none for other bytes (and
// for sizes beyond int).
std::optional<std::pair<int, int>> ImageSizeFromHeader(std::string_view bytes);

// The largest width and height the decoders take by default (the most a server config allows):
// a hundred bytes can declare a 65535 x 65535 JPEG, gigabytes and seconds to decode.
inline constexpr int kMaxDecodedSide = 8192;

// JPEG or PNG bytes to CV_8UC3 BGR. Grey images become three equal channels; images with alpha
// are composited onto `background` (white by default, as NeRF data sets expect). Bytes that are
// not JPEG or PNG by their header, or declare a side beyond `max_side`, are INVALID_ARGUMENT
// before any decoding.
absl::StatusOr<cv::Mat> DecodeColor(std::string_view bytes, int max_side = kMaxDecodedSide);
absl::StatusOr<cv::Mat> ReadColorFile(const std::filesystem::path& path);

// CV_32FC1 metres to 16-bit PNG bytes. Depth that is 0, non-finite, or beyond the 16-bit range
// (65534 units) is written as 0.
absl::StatusOr<std::string> EncodeDepthPng(const cv::Mat& depth_m, double metres_per_unit = 1e-3);
// 16-bit PNG bytes to CV_32FC1 metres; 0 and 65535 become 0. Sides beyond `max_side` as for
// DecodeColor.
absl::StatusOr<cv::Mat> DecodeDepthPng(std::string_view bytes, double metres_per_unit = 1e-3,
                                       int max_side = kMaxDecodedSide);
absl::StatusOr<cv::Mat> ReadDepthFile(const std::filesystem::path& path,
                                      double metres_per_unit = 1e-3);

// Whole-file helpers with errors that name the path.
absl::StatusOr<std::string> ReadFileBytes(const std::filesystem::path& path);
absl::Status WriteFileBytes(const std::filesystem::path& path, std::string_view bytes);

}  // namespace p2a
