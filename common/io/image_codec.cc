#include "common/io/image_codec.h"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <tuple>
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

// The header's geometry when the decoders may go ahead: only JPEG and PNG reach imdecode (it
// would hand other bytes to every decoder OpenCV has, OpenEXR and TIFF among them), and only up
// to max_side and max_bytes, checked before decoding allocates anything. fuzz/image_codec_fuzzer
// found both: 75 bytes that OpenEXR took over 10 s to refuse, and a 118-byte JPEG of 1 GB.
absl::StatusOr<ImageGeometry> CheckHeader(std::string_view bytes, int max_side, int64_t max_bytes,
                                          std::string_view what) {
  const std::optional<ImageGeometry> geometry = ImageGeometryFromHeader(bytes);
  if (!geometry) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %d bytes do not begin as a JPEG or PNG", what, bytes.size()));
  }
  const ImageGeometry& g = *geometry;
  if (g.width < 1 || g.height < 1 || g.width > max_side || g.height > max_side) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: declares %dx%d, beyond 1 to %d a side",
                                                      what, g.width, g.height, max_side));
  }
  if (g.DecodedBytes() > max_bytes) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: declares %dx%d %s, %d bytes decoded, beyond the budget of %d bytes",
                        what, g.width, g.height, g.kind, g.DecodedBytes(), max_bytes));
  }
  return g;
}

// A PNG colour type's name and channels as OpenCV decodes it (palette and grey+alpha as BGRA);
// none for a bit depth that PNG does not define for the colour type.
std::optional<std::pair<const char*, int>> PngColour(int colour_type, int bit_depth) {
  const bool up_to_8 = bit_depth == 1 || bit_depth == 2 || bit_depth == 4 || bit_depth == 8;
  const bool eight_or_16 = bit_depth == 8 || bit_depth == 16;
  switch (colour_type) {
    case 0:
      if (up_to_8 || bit_depth == 16) return std::make_pair("grey", 1);
      break;
    case 2:
      if (eight_or_16) return std::make_pair("RGB", 3);
      break;
    case 3:
      if (up_to_8) return std::make_pair("palette", 4);
      break;
    case 4:
      if (eight_or_16) return std::make_pair("grey+alpha", 4);
      break;
    case 6:
      if (eight_or_16) return std::make_pair("RGBA", 4);
      break;
  }
  return std::nullopt;
}

// The offset of a JPEG's start-of-frame marker (SOF0..SOF15 but DHT, JPG and DAC), found through
// the segments after SOI as libjpeg finds it (so that the size read here is the size it decodes):
// bytes up to the next 0xFF are skipped, 0xFF fill bytes too, 0xFF 0x00 is no marker, and TEM and
// RST0..7 carry no length. The frame header's first 10 bytes must be present. SOI must be
// followed by a marker (FF D8 FF, the signature imdecode gives to libjpeg): other bytes after FF D8
// went to whichever decoder claimed them, GDCM's DICOM reader among them, which aborts on bad
// input.
std::optional<size_t> FindJpegFrame(std::string_view b) {
  if (b.size() < 4 || static_cast<uint8_t>(b[0]) != 0xFF || static_cast<uint8_t>(b[1]) != 0xD8 ||
      static_cast<uint8_t>(b[2]) != 0xFF) {
    return std::nullopt;
  }
  size_t at = 2;
  for (;;) {
    while (at < b.size() && static_cast<uint8_t>(b[at]) != 0xFF) ++at;
    while (at + 1 < b.size() && static_cast<uint8_t>(b[at + 1]) == 0xFF) ++at;
    if (at + 1 >= b.size()) return std::nullopt;
    const uint8_t marker = static_cast<uint8_t>(b[at + 1]);
    if (marker == 0x00 || marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) {
      at += 2;
      continue;
    }
    if (at + 4 > b.size()) return std::nullopt;
    const uint32_t length = BigEndian(b, at + 2, 2);
    if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC) {
      if (at + 10 > b.size()) return std::nullopt;
      return at;
    }
    if (length < 2) return std::nullopt;
    at += 2 + length;
  }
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

int64_t ImageGeometry::DecodedBytes() const {
  const int64_t row = int64_t{width} * channels * bytes_per_sample;
  if (row <= 0 || height <= 0) return 0;
  return height > INT64_MAX / row ? INT64_MAX : row * height;
}

std::optional<ImageGeometry> ImageGeometryFromHeader(std::string_view b) {
  std::optional<std::pair<int, int>> size = ImageSizeFromHeader(b);
  if (!size) return std::nullopt;
  ImageGeometry g;
  std::tie(g.width, g.height) = *size;
  if (IsPng(b)) {
    if (b.size() < 26) return std::nullopt;
    const int bit_depth = static_cast<uint8_t>(b[24]);
    const int colour_type = static_cast<uint8_t>(b[25]);
    const std::optional<std::pair<const char*, int>> colour = PngColour(colour_type, bit_depth);
    if (!colour) return std::nullopt;
    g.channels = colour->second;
    g.bytes_per_sample = bit_depth == 16 ? 2 : 1;  // OpenCV widens 1 to 4 bits to 8
    g.grey = colour_type == 0;
    g.kind = absl::StrFormat("%d-bit %s", bit_depth, colour->first);
    return g;
  }
  const size_t frame = FindJpegFrame(b).value();  // ImageSizeFromHeader found it
  const int precision = static_cast<uint8_t>(b[frame + 4]);
  g.channels = static_cast<uint8_t>(b[frame + 9]);
  g.bytes_per_sample = precision > 8 ? 2 : 1;
  g.kind = absl::StrFormat("%d-bit %d-component JPEG", precision, g.channels);
  return g;
}

std::optional<std::pair<int, int>> ImageSizeFromHeader(std::string_view b) {
  const auto size = [](uint32_t width, uint32_t height) -> std::optional<std::pair<int, int>> {
    if (width > INT32_MAX || height > INT32_MAX) return std::nullopt;
    return std::make_pair(static_cast<int>(width), static_cast<int>(height));
  };
  // PNG: signature, then the IHDR chunk with width and height.
  if (b.size() >= 24 && IsPng(b) && b.substr(12, 4) == "IHDR") {
    return size(BigEndian(b, 16, 4), BigEndian(b, 20, 4));
  }
  const std::optional<size_t> frame = FindJpegFrame(b);
  if (!frame) return std::nullopt;
  return size(BigEndian(b, *frame + 7, 2), BigEndian(b, *frame + 5, 2));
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

absl::StatusOr<cv::Mat> DecodeColor(std::string_view bytes, int max_side,
                                    int64_t max_decoded_bytes) {
  if (bytes.empty()) return absl::InvalidArgumentError("colour image bytes are empty");
  absl::StatusOr<ImageGeometry> geometry =
      CheckHeader(bytes, max_side, max_decoded_bytes, "colour image");
  if (!geometry.ok()) return geometry.status();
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

absl::StatusOr<cv::Mat> DecodeDepthPng(std::string_view bytes, double metres_per_unit, int max_side,
                                       int64_t max_decoded_bytes) {
  if (!(metres_per_unit > 0) || !std::isfinite(metres_per_unit)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("depth metres_per_unit must be positive, got %g", metres_per_unit));
  }
  if (bytes.empty()) return absl::InvalidArgumentError("depth image bytes are empty");
  if (!IsPng(bytes)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("depth image: %d bytes are not a 16-bit single-channel PNG", bytes.size()));
  }
  absl::StatusOr<ImageGeometry> geometry =
      CheckHeader(bytes, max_side, max_decoded_bytes, "depth image");
  if (!geometry.ok()) return geometry.status();
  // IMREAD_ANYDEPTH would turn a 16-bit RGB PNG into grey "depth" without a word.
  if (!geometry->grey || geometry->bytes_per_sample != 2) {
    return absl::InvalidArgumentError(
        absl::StrFormat("depth image: declares %dx%d %s; depth must be a 16-bit single-channel "
                        "(grey) PNG",
                        geometry->width, geometry->height, geometry->kind));
  }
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
