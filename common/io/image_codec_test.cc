#include "common/io/image_codec.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace p2a {
namespace {

cv::Mat Pattern() {
  cv::Mat image(40, 64, CV_8UC3);
  image.forEach<cv::Vec3b>([](cv::Vec3b& p, const int* pos) {
    p = cv::Vec3b(pos[1] * 4, pos[0] * 6, (pos[0] + pos[1]) % 256);
  });
  return image;
}

TEST(ImageCodecTest, PngColourIsLossless) {
  const cv::Mat image = Pattern();
  absl::StatusOr<std::string> bytes = EncodeColor(image, ImageFormat::kPng);
  ASSERT_TRUE(bytes.ok());
  absl::StatusOr<cv::Mat> back = DecodeColor(*bytes);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(cv::norm(image, *back, cv::NORM_INF), 0);
}

TEST(ImageCodecTest, JpegColourIsClose) {
  const cv::Mat image = Pattern();
  absl::StatusOr<std::string> bytes = EncodeColor(image, ImageFormat::kJpeg, 95);
  ASSERT_TRUE(bytes.ok());
  absl::StatusOr<cv::Mat> back = DecodeColor(*bytes);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->type(), CV_8UC3);
  EXPECT_LT(cv::norm(image, *back, cv::NORM_L1) / image.total() / 3, 4.0);
}

TEST(ImageCodecTest, DepthRoundTripKeepsMillimetresAndInvalids) {
  cv::Mat depth(4, 5, CV_32FC1, cv::Scalar(0.5f));
  depth.at<float>(0, 0) = 0.f;            // no measurement
  depth.at<float>(0, 1) = 1.2344f;        // rounds to 1.234
  depth.at<float>(0, 2) = 80.f;           // beyond 16 bits of millimetres
  depth.at<float>(0, 3) = std::nanf("");  // not a number
  absl::StatusOr<std::string> bytes = EncodeDepthPng(depth, 1e-3);
  ASSERT_TRUE(bytes.ok());
  absl::StatusOr<cv::Mat> back = DecodeDepthPng(*bytes, 1e-3);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->at<float>(0, 0), 0.f);
  EXPECT_NEAR(back->at<float>(0, 1), 1.234f, 1e-6);
  EXPECT_EQ(back->at<float>(0, 2), 0.f);
  EXPECT_EQ(back->at<float>(0, 3), 0.f);
  EXPECT_NEAR(back->at<float>(3, 4), 0.5f, 1e-6);
}

TEST(ImageCodecTest, Depth65535IsInvalid) {
  cv::Mat units(2, 2, CV_16UC1, cv::Scalar(1000));
  units.at<uint16_t>(1, 1) = 65535;
  std::vector<uchar> png;
  ASSERT_TRUE(cv::imencode(".png", units, png));
  absl::StatusOr<cv::Mat> depth = DecodeDepthPng(std::string(png.begin(), png.end()), 1e-3);
  ASSERT_TRUE(depth.ok());
  EXPECT_EQ(depth->at<float>(1, 1), 0.f);
  EXPECT_FLOAT_EQ(depth->at<float>(0, 0), 1.0f);
}

TEST(ImageCodecTest, BadInputGivesClearErrors) {
  EXPECT_EQ(DecodeColor("not an image").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodeColor("").status().code(), absl::StatusCode::kInvalidArgument);
  absl::StatusOr<std::string> colour_png = EncodeColor(Pattern(), ImageFormat::kPng);
  EXPECT_NE(DecodeDepthPng(*colour_png).status().message().find("16-bit"), std::string::npos);
  EXPECT_FALSE(EncodeDepthPng(cv::Mat(2, 2, CV_8UC1)).ok());
  EXPECT_NE(EncodeColor(Pattern(), ImageFormat::kJpeg, 0).status().message().find("jpeg_quality"),
            std::string::npos);
  EXPECT_EQ(ReadColorFile("/nonexistent/x.png").status().code(), absl::StatusCode::kNotFound);
}

// Regression (fuzz/image_codec_fuzzer): other formats OpenCV reads are refused before decoding.
// An OpenEXR header of 75 bytes (the fuzzer's input, fuzz/corpus/image_codec_fuzzer/) took
// OpenEXR over 10 s to refuse; a PPM would have decoded.
TEST(ImageCodecTest, OnlyPngAndJpegAreDecoded) {
  std::vector<uchar> ppm, tiff;
  ASSERT_TRUE(cv::imencode(".ppm", Pattern(), ppm));
  ASSERT_TRUE(cv::imencode(".tiff", Pattern(), tiff));
  const std::string exr_header("v/1\x01\x02\0\0\0", 8);
  for (const std::string& bytes :
       {std::string(ppm.begin(), ppm.end()), std::string(tiff.begin(), tiff.end()), exr_header}) {
    const absl::Status colour = DecodeColor(bytes).status();
    EXPECT_EQ(colour.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(colour.message().find("JPEG or PNG"), std::string::npos) << colour;
    EXPECT_EQ(DecodeDepthPng(bytes).status().code(), absl::StatusCode::kInvalidArgument);
  }
  cv::Mat units(2, 2, CV_16UC1, cv::Scalar(1000));
  std::vector<uchar> depth_tiff;
  ASSERT_TRUE(cv::imencode(".tiff", units, depth_tiff));
  EXPECT_FALSE(DecodeDepthPng(std::string(depth_tiff.begin(), depth_tiff.end())).ok());
}

// Regression (fuzz/image_codec_fuzzer): a 118-byte JPEG declared a 1 GB image, and decoding it took
// over 10 s. Sizes are read from the header and refused before decoding.
TEST(ImageCodecTest, DeclaredSizesBeyondTheLimitAreRefusedBeforeDecoding) {
  std::string jpeg = EncodeColor(Pattern(), ImageFormat::kJpeg).value();
  ASSERT_EQ(ImageSizeFromHeader(jpeg), std::make_pair(64, 40));
  const size_t sof = jpeg.find("\xFF\xC0");
  ASSERT_NE(sof, std::string::npos);
  jpeg[sof + 5] = jpeg[sof + 7] = '\xEA';  // height and width 0xEA.. > 59000
  ASSERT_GT(ImageSizeFromHeader(jpeg)->first, kMaxDecodedSide);
  const absl::Status big = DecodeColor(jpeg).status();
  EXPECT_EQ(big.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(big.message().find("declares"), std::string::npos) << big;

  const std::string png = EncodeColor(Pattern(), ImageFormat::kPng).value();
  EXPECT_EQ(DecodeColor(png, 64).value().cols, 64);
  EXPECT_EQ(DecodeColor(png, 63).status().code(), absl::StatusCode::kInvalidArgument);
  std::string huge = png;
  huge.replace(16, 4, "\xFF\xFF\xFF\xFF");  // IHDR width beyond int
  EXPECT_FALSE(ImageSizeFromHeader(huge).has_value());
  EXPECT_EQ(DecodeColor(huge).status().code(), absl::StatusCode::kInvalidArgument);
  const std::string depth = EncodeDepthPng(cv::Mat(40, 64, CV_32FC1, cv::Scalar(1.f))).value();
  EXPECT_EQ(DecodeDepthPng(depth, 1e-3, 63).status().code(), absl::StatusCode::kInvalidArgument);
}

// Regression (fuzz/image_codec_fuzzer): a JPEG with stray bytes between its segments, which
// libjpeg skips (0xFF 0x00 is no marker), decoded to a size other than the header reader found.
TEST(ImageCodecTest, StrayBytesBetweenJpegSegmentsAreSkippedAsTheDecoderSkipsThem) {
  const std::string jpeg = EncodeColor(Pattern(), ImageFormat::kJpeg).value();
  // 0xFF 0x00 followed by what a reader that took it for a marker reads as a 64-byte length,
  // which lands it inside the next segments and off the frame header.
  std::string stray = jpeg.substr(0, 2) + std::string("\xFF\x00\x00\x40", 4) +
                      std::string("\xFF\x00", 2) + jpeg.substr(2);
  const absl::StatusOr<cv::Mat> decoded = DecodeColor(stray);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(ImageSizeFromHeader(stray), std::make_pair(decoded->cols, decoded->rows));
  EXPECT_EQ(ImageSizeFromHeader(stray), std::make_pair(64, 40));
  // Restart and TEM markers carry no length.
  const std::string tem = jpeg.substr(0, 2) + std::string("\xFF\x01\xFF\xD3", 4) + jpeg.substr(2);
  EXPECT_EQ(ImageSizeFromHeader(tem), std::make_pair(64, 40));
}

TEST(ImageCodecTest, HeadersDeclareTheDecodedGeometry) {
  const std::string png = EncodeColor(Pattern(), ImageFormat::kPng).value();
  const ImageGeometry rgb = ImageGeometryFromHeader(png).value();
  EXPECT_EQ(rgb.width, 64);
  EXPECT_EQ(rgb.height, 40);
  EXPECT_EQ(rgb.channels, 3);
  EXPECT_EQ(rgb.bytes_per_sample, 1);
  EXPECT_EQ(rgb.kind, "8-bit RGB");
  EXPECT_EQ(rgb.DecodedBytes(), 64 * 40 * 3);

  cv::Mat wide(40, 64, CV_16UC3, cv::Scalar(1000, 2000, 3000));
  std::vector<uchar> wide_png;
  ASSERT_TRUE(cv::imencode(".png", wide, wide_png));
  const ImageGeometry rgb16 =
      ImageGeometryFromHeader(std::string(wide_png.begin(), wide_png.end())).value();
  EXPECT_EQ(rgb16.kind, "16-bit RGB");
  EXPECT_EQ(rgb16.DecodedBytes(), 64 * 40 * 3 * 2);

  const std::string jpeg = EncodeColor(Pattern(), ImageFormat::kJpeg).value();
  EXPECT_EQ(ImageGeometryFromHeader(jpeg).value().kind, "8-bit 3-component JPEG");
  cv::Mat grey(40, 64, CV_8UC1, cv::Scalar(90));
  const std::string grey_jpeg = EncodeColor(grey, ImageFormat::kJpeg).value();
  EXPECT_EQ(ImageGeometryFromHeader(grey_jpeg).value().channels, 1);

  std::string palette16 = png;
  palette16[24] = 16;  // bit depth 16 with colour type 3: no such PNG
  palette16[25] = 3;
  EXPECT_FALSE(ImageGeometryFromHeader(palette16).has_value());
  EXPECT_EQ(DecodeColor(palette16).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(ImageGeometryFromHeader("not an image").has_value());
}

// A PNG whose IHDR declares 8192x8192 at 16 bits (400 MB decoded; the real one was 522 KB) is
// refused from its header, so the decoder never sees its data (here: far too short to decode).
TEST(ImageCodecTest, DecodedSizesBeyondTheBudgetAreRefusedBeforeDecoding) {
  const std::string png = EncodeColor(Pattern(), ImageFormat::kPng).value();
  EXPECT_TRUE(DecodeColor(png, kMaxDecodedSide, 64 * 40 * 3).ok());
  const absl::Status tight = DecodeColor(png, kMaxDecodedSide, 64 * 40 * 3 - 1).status();
  EXPECT_EQ(tight.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(tight.message().find("colour image: declares 64x40 8-bit RGB, 7680 bytes decoded, "
                                 "beyond the budget of 7679 bytes"),
            std::string::npos)
      << tight;

  std::string bomb = png;
  bomb.replace(16, 10, std::string("\0\0\x20\0\0\0\x20\0\x10\x02", 10));
  const absl::Status refused = DecodeColor(bomb).status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.message().find("declares 8192x8192 16-bit RGB, 402653184 bytes decoded, "
                                   "beyond the budget of 67108864 bytes"),
            std::string::npos)
      << refused;

  const std::string depth = EncodeDepthPng(cv::Mat(40, 64, CV_32FC1, cv::Scalar(1.f))).value();
  EXPECT_TRUE(DecodeDepthPng(depth, 1e-3, kMaxDecodedSide, 64 * 40 * 2).ok());
  EXPECT_EQ(DecodeDepthPng(depth, 1e-3, kMaxDecodedSide, 64 * 40 * 2 - 1).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// IMREAD_ANYDEPTH reads a 16-bit RGB PNG as grey: it must not pass for depth.
TEST(ImageCodecTest, DepthMustBeASingleChannelSixteenBitPng) {
  cv::Mat rgb(40, 64, CV_16UC3, cv::Scalar(1000, 2000, 3000));
  std::vector<uchar> rgb_png;
  ASSERT_TRUE(cv::imencode(".png", rgb, rgb_png));
  const absl::Status colour = DecodeDepthPng(std::string(rgb_png.begin(), rgb_png.end())).status();
  EXPECT_EQ(colour.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(colour.message().find("declares 64x40 16-bit RGB"), std::string::npos) << colour;

  cv::Mat grey8(40, 64, CV_8UC1, cv::Scalar(7));
  std::vector<uchar> grey8_png;
  ASSERT_TRUE(cv::imencode(".png", grey8, grey8_png));
  const absl::Status narrow =
      DecodeDepthPng(std::string(grey8_png.begin(), grey8_png.end())).status();
  EXPECT_NE(narrow.message().find("8-bit grey"), std::string::npos) << narrow;
}

// Regression (fuzz/image_codec_fuzzer, fuzz/corpus/.../regression_dicom_after_soi_abort.bin): bytes
// that began FF D8 but no marker after it, with "DICM" at offset 128, passed the JPEG header check
// and went to GDCM's DICOM reader, which aborted the process. Only FF D8 FF is taken for a JPEG;
// a real JPEG whose comment puts "DICM" at 128 still goes to libjpeg and decodes.
TEST(ImageCodecTest, DicomSignatureBehindAJpegStartIsNeverHandedToGdcm) {
  std::string dicom_after_soi("\xFF\xD8\x7A\xFF\xE0\x00\x10\x4A", 8);
  dicom_after_soi.resize(128, '\xFF');
  dicom_after_soi += std::string("DICM\x02\x00\x00\x00\xFF\xC0\x00\x11\x65\x00\x04\x03", 16);
  const absl::Status refused = DecodeColor(dicom_after_soi).status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.message().find("JPEG or PNG"), std::string::npos) << refused;
  EXPECT_FALSE(ImageSizeFromHeader(dicom_after_soi).has_value());

  const std::string jpeg = EncodeColor(Pattern(), ImageFormat::kJpeg).value();
  std::string comment(130, ' ');  // payload from offset 6: "DICM" lands at 6 + 122 = 128
  comment.replace(122, 4, "DICM");
  const std::string commented =
      jpeg.substr(0, 2) + std::string("\xFF\xFE\x00\x84", 4) + comment + jpeg.substr(2);
  ASSERT_EQ(commented.substr(128, 4), "DICM");
  const absl::StatusOr<cv::Mat> decoded = DecodeColor(commented);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->cols, 64);
  EXPECT_EQ(decoded->rows, 40);
}

}  // namespace
}  // namespace p2a
