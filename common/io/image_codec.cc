#include "common/io/image_codec.h"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "absl/strings/str_format.h"

namespace p2a {
namespace {

cv::Mat BytesAsMat(std::string_view bytes) {
  return cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1,
                 const_cast<char*>(bytes.data()));  // imdecode only reads it
}

uint32_t BigEndian(std::string_view b, size_t at, int bytes) {
  uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | static_cast<uint8_t>(b[at + i]);
  return v;
}

bool IsPng(std::string_view b) {
  return b.substr(0, 8) == std::string_view("\x89PNG\r\n\x1a\n", 8);
}

// The header's size when the decoders may go ahead: only JPEG and PNG reach imdecode (it would
// hand other bytes to every decoder OpenCV has, OpenEXR and TIFF among them), and only up to
// max_side, checked before decoding allocates anything. fuzz/image_codec_fuzzer found both:
// 75 bytes that OpenEXR took over 10 s to refuse, and a 118-byte JPEG of 1 GB.
absl::Status CheckHeader(std::string_view bytes, int max_side, std::string_view what) {
  const std::optional<std::pair<int, int>> size = ImageSizeFromHeader(bytes);
  if (!size) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %d bytes do not begin as a JPEG or PNG", what, bytes.size()));
  }
  const auto [width, height] = *size;
  if (width < 1 || height < 1 || width > max_side || height > max_side) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: declares %dx%d, beyond 1 to %d a side",
                                                      what, width, height, max_side));
  }
  return absl::OkStatus();
}

std::string BufferToString(const std::vector<uchar>& buffer) {
  return std::string(buffer.begin(), buffer.end());
}

// Alpha-composites a BGRA image onto white, as NeRF data sets expect.
cv::Mat CompositeOnWhite(const cv::Mat& bgra) {
  cv::Mat out(bgra.size(), CV_8UC3);
  bgra.forEach<cv::Vec4b>([&](const cv::Vec4b& p, const int* pos) {
    const float a = p[3] / 255.f;
    cv::Vec3b& q = out.at<cv::Vec3b>(pos[0], pos[1]);
    for (int c = 0; c < 3; ++c) q[c] = cv::saturate_cast<uchar>(p[c] * a + 255.f * (1.f - a));
  });
  return out;
}

}  // namespace

std::optional<std::pair<int, int>> ImageSizeFromHeader(std::string_view b) {
  const auto size = [](uint32_t width, uint32_t height) -> std::optional<std::pair<int, int>> {
    if (width > INT32_MAX || height > INT32_MAX) return std::nullopt;
    return std::make_pair(static_cast<int>(width), static_cast<int>(height));
  };
  // PNG: signature, then the IHDR chunk with width and height.
  if (b.size() >= 24 && IsPng(b) && b.substr(12, 4) == "IHDR") {
    return size(BigEndian(b, 16, 4), BigEndian(b, 20, 4));
  }
  // JPEG: segments after SOI up to a start-of-frame marker (SOF0..SOF15 but DHT, JPG and DAC).
  if (b.size() < 4 || static_cast<uint8_t>(b[0]) != 0xFF || static_cast<uint8_t>(b[1]) != 0xD8) {
    return std::nullopt;
  }
  size_t at = 2;
  while (at + 4 <= b.size()) {
    if (static_cast<uint8_t>(b[at]) != 0xFF) return std::nullopt;
    const uint8_t marker = static_cast<uint8_t>(b[at + 1]);
    if (marker == 0xFF) {  // fill byte
      ++at;
      continue;
    }
    const uint32_t length = BigEndian(b, at + 2, 2);
    if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC) {
      if (at + 9 > b.size()) return std::nullopt;
      return size(BigEndian(b, at + 7, 2), BigEndian(b, at + 5, 2));
    }
    if (length < 2) return std::nullopt;
    at += 2 + length;
  }
  return std::nullopt;
}

absl::StatusOr<std::string> EncodeColor(const cv::Mat& image, ImageFormat format,
                                        int jpeg_quality) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 3 && image.channels() != 1)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "colour image must be 8-bit with 1 or 3 channels, got %dx%d, depth %d, %d channels",
        image.cols, image.rows, image.depth(), image.channels()));
  }
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    return absl::InvalidArgumentError(
        absl::StrFormat("jpeg_quality must lie in [1, 100], got %d", jpeg_quality));
  }
  std::vector<uchar> buffer;
  const bool ok =
      format == ImageFormat::kJpeg
          ? cv::imencode(".jpg", image, buffer, {cv::IMWRITE_JPEG_QUALITY, jpeg_quality})
          : cv::imencode(".png", image, buffer, {cv::IMWRITE_PNG_COMPRESSION, 1});
  if (!ok) return absl::InternalError("OpenCV failed to encode the colour image");
  return BufferToString(buffer);
}

absl::StatusOr<cv::Mat> DecodeColor(std::string_view bytes, int max_side) {
  if (bytes.empty()) return absl::InvalidArgumentError("colour image bytes are empty");
  if (absl::Status s = CheckHeader(bytes, max_side, "colour image"); !s.ok()) return s;
  cv::Mat image = cv::imdecode(BytesAsMat(bytes), cv::IMREAD_UNCHANGED);
  if (image.empty()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("colour image: %d bytes are not a decodable JPEG or PNG", bytes.size()));
  }
  if (image.depth() == CV_16U) image.convertTo(image, CV_8U, 1.0 / 257.0);
  if (image.depth() != CV_8U) {
    return absl::InvalidArgumentError(
        absl::StrFormat("colour image has unsupported pixel depth %d", image.depth()));
  }
  switch (image.channels()) {
    case 1:
      cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
      return image;
    case 3:
      return image;
    case 4:
      return CompositeOnWhite(image);
    default:
      return absl::InvalidArgumentError(
          absl::StrFormat("colour image has %d channels; expected 1, 3 or 4", image.channels()));
  }
}

absl::StatusOr<std::string> EncodeDepthPng(const cv::Mat& depth_m, double metres_per_unit) {
  if (depth_m.empty() || depth_m.type() != CV_32FC1) {
    return absl::InvalidArgumentError(
        absl::StrFormat("depth image must be CV_32FC1 metres, got %dx%d of type %d", depth_m.cols,
                        depth_m.rows, depth_m.type()));
  }
  if (!(metres_per_unit > 0) || !std::isfinite(metres_per_unit)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("depth metres_per_unit must be positive, got %g", metres_per_unit));
  }
  cv::Mat units(depth_m.size(), CV_16UC1);
  depth_m.forEach<float>([&](const float& d, const int* pos) {
    const double u = std::round(d / metres_per_unit);
    units.at<uint16_t>(pos[0], pos[1]) =
        (std::isfinite(d) && d > 0 && u >= 1 && u <= 65534) ? static_cast<uint16_t>(u) : 0;
  });
  std::vector<uchar> buffer;
  if (!cv::imencode(".png", units, buffer, {cv::IMWRITE_PNG_COMPRESSION, 1})) {
    return absl::InternalError("OpenCV failed to encode the depth PNG");
  }
  return BufferToString(buffer);
}

absl::StatusOr<cv::Mat> DecodeDepthPng(std::string_view bytes, double metres_per_unit,
                                       int max_side) {
  if (!(metres_per_unit > 0) || !std::isfinite(metres_per_unit)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("depth metres_per_unit must be positive, got %g", metres_per_unit));
  }
  if (bytes.empty()) return absl::InvalidArgumentError("depth image bytes are empty");
  if (!IsPng(bytes)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("depth image: %d bytes are not a 16-bit single-channel PNG", bytes.size()));
  }
  if (absl::Status s = CheckHeader(bytes, max_side, "depth image"); !s.ok()) return s;
  const cv::Mat units = cv::imdecode(BytesAsMat(bytes), cv::IMREAD_ANYDEPTH);
  if (units.empty() || units.type() != CV_16UC1) {
    return absl::InvalidArgumentError(
        absl::StrFormat("depth image: %d bytes are not a 16-bit single-channel PNG", bytes.size()));
  }
  cv::Mat depth(units.size(), CV_32FC1);
  units.forEach<uint16_t>([&](const uint16_t& u, const int* pos) {
    depth.at<float>(pos[0], pos[1]) =
        (u == 0 || u == 0xFFFF) ? 0.f : static_cast<float>(u * metres_per_unit);
  });
  return depth;
}

absl::StatusOr<std::string> ReadFileBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrFormat("cannot open %s", path.string()));
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return absl::DataLossError(absl::StrFormat("error reading %s", path.string()));
  return bytes;
}

absl::Status WriteFileBytes(const std::filesystem::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) return absl::InternalError(absl::StrFormat("cannot write %s", path.string()));
  return absl::OkStatus();
}

absl::StatusOr<cv::Mat> ReadColorFile(const std::filesystem::path& path) {
  absl::StatusOr<std::string> bytes = ReadFileBytes(path);
  if (!bytes.ok()) return bytes.status();
  absl::StatusOr<cv::Mat> image = DecodeColor(*bytes);
  if (!image.ok()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %s", path.string(), std::string(image.status().message())));
  }
  return image;
}

absl::StatusOr<cv::Mat> ReadDepthFile(const std::filesystem::path& path, double metres_per_unit) {
  absl::StatusOr<std::string> bytes = ReadFileBytes(path);
  if (!bytes.ok()) return bytes.status();
  absl::StatusOr<cv::Mat> depth = DecodeDepthPng(*bytes, metres_per_unit);
  if (!depth.ok()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %s", path.string(), std::string(depth.status().message())));
  }
  return depth;
}

}  // namespace p2a
