#include "common/io/image_codec.h"

#include <cmath>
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

absl::StatusOr<cv::Mat> DecodeColor(std::string_view bytes) {
  if (bytes.empty()) return absl::InvalidArgumentError("colour image bytes are empty");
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

absl::StatusOr<cv::Mat> DecodeDepthPng(std::string_view bytes, double metres_per_unit) {
  if (!(metres_per_unit > 0) || !std::isfinite(metres_per_unit)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("depth metres_per_unit must be positive, got %g", metres_per_unit));
  }
  if (bytes.empty()) return absl::InvalidArgumentError("depth image bytes are empty");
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
