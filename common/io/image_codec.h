// Image encoding and decoding through OpenCV. Colour images are CV_8UC3 in OpenCV's BGR order
// everywhere in the project; depth images are CV_32FC1 metres with 0 meaning "no measurement".
// On disk and on the wire depth is 16-bit PNG in units of `metres_per_unit`, 0 and 65535 invalid.
#pragma once

#include <cstdint>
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

// What a PNG's IHDR or a JPEG's SOF declares, read without decoding.
struct ImageGeometry {
  int width = 0;
  int height = 0;
  int channels = 0;          // samples per pixel as decoded (a palette or grey+alpha PNG: 4)
  int bytes_per_sample = 0;  // 1, or 2 for PNG's 16 bits and JPEG's 12 or 16
  bool grey = false;         // a single-channel PNG (colour type 0)
  std::string kind;          // for messages: "16-bit RGB", "8-bit 3-component JPEG"

  // width x height x channels x bytes_per_sample, saturated at INT64_MAX.
  int64_t DecodedBytes() const;
};
// None for bytes that are not a PNG or JPEG by their header, for a PNG bit depth and colour
// type that PNG does not define, and for sizes beyond int.
std::optional<ImageGeometry> ImageGeometryFromHeader(std::string_view bytes);

// The largest width and height the decoders take by default (the most a server config allows):
// a hundred bytes can declare a 65535 x 65535 JPEG, gigabytes and seconds to decode.
inline constexpr int kMaxDecodedSide = 8192;
// The most one decoded image may take by default (ImageGeometry::DecodedBytes): 522 KB of PNG
// can declare 8192 x 8192 at 16 bits, 400 MB decoded. 64 MiB holds 4K RGBA at 16 bits.
inline constexpr int64_t kMaxDecodedBytes = int64_t{64} << 20;

// JPEG or PNG bytes to CV_8UC3 BGR. Grey images become three equal channels; images with alpha
// are composited onto `background` (white by default, as NeRF data sets expect). Bytes that are
// not JPEG or PNG by their header, declare a side beyond `max_side`, or more than
// `max_decoded_bytes` decoded, are INVALID_ARGUMENT before any decoding.
absl::StatusOr<cv::Mat> DecodeColor(std::string_view bytes, int max_side = kMaxDecodedSide,
                                    int64_t max_decoded_bytes = kMaxDecodedBytes);
absl::StatusOr<cv::Mat> ReadColorFile(const std::filesystem::path& path);

// CV_32FC1 metres to 16-bit PNG bytes. Depth that is 0, non-finite, or beyond the 16-bit range
// (65534 units) is written as 0.
absl::StatusOr<std::string> EncodeDepthPng(const cv::Mat& depth_m, double metres_per_unit = 1e-3);
// 16-bit single-channel PNG bytes to CV_32FC1 metres; 0 and 65535 become 0. Any other PNG (RGB,
// 8-bit) is refused from its header, as are sides and sizes beyond the limits (as for
// DecodeColor).
absl::StatusOr<cv::Mat> DecodeDepthPng(std::string_view bytes, double metres_per_unit = 1e-3,
                                       int max_side = kMaxDecodedSide,
                                       int64_t max_decoded_bytes = kMaxDecodedBytes);
absl::StatusOr<cv::Mat> ReadDepthFile(const std::filesystem::path& path,
                                      double metres_per_unit = 1e-3);

// Whole-file helpers with errors that name the path.
absl::StatusOr<std::string> ReadFileBytes(const std::filesystem::path& path);
absl::Status WriteFileBytes(const std::filesystem::path& path, std::string_view bytes);

}  // namespace p2a
