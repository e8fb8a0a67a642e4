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

}  // namespace
}  // namespace p2a
