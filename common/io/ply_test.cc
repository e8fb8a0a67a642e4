#include "common/io/ply.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace p2a {
namespace {

TEST(PlyTest, RoundTripWithNormalsColoursAndChannels) {
  PointCloud cloud;
  for (int i = 0; i < 10; ++i) {
    cloud.points.emplace_back(0.1f * i, -0.2f * i, 1.f + i);
    cloud.normals.emplace_back(0.f, 0.f, 1.f);
    cloud.colors_rgb.push_back({static_cast<uint8_t>(20 * i), 7, 250});
    cloud.channels["relevancy"].push_back(i / 10.f);
  }
  const std::filesystem::path path = std::filesystem::temp_directory_path() / "p2a_ply_test.ply";
  ASSERT_TRUE(WritePly(cloud, path).ok());
  absl::StatusOr<PointCloud> back = ReadPly(path);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->size(), 10u);
  EXPECT_EQ(back->points[7], cloud.points[7]);
  EXPECT_EQ(back->normals[3], cloud.normals[3]);
  EXPECT_EQ(back->colors_rgb[9], cloud.colors_rgb[9]);
  EXPECT_EQ(back->channels.at("relevancy"), cloud.channels.at("relevancy"));
  std::filesystem::remove(path);
}

TEST(PlyTest, DecodesBytesAndNamesTheSourceInErrors) {
  PointCloud cloud;
  cloud.points = {{1.f, 2.f, 3.f}, {4.f, 5.f, 6.f}};
  cloud.channels["relevancy_0"] = {0.25f, 0.75f};
  absl::StatusOr<std::string> bytes = EncodePly(cloud);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  absl::StatusOr<PointCloud> back = DecodePly(*bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->points, cloud.points);
  EXPECT_EQ(back->channels.at("relevancy_0"), cloud.channels.at("relevancy_0"));
  const absl::StatusOr<PointCloud> cut =
      DecodePly(bytes->substr(0, bytes->size() - 3), "cloud_ready.ply");
  EXPECT_EQ(cut.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(cut.status().message().find("cloud_ready.ply"), std::string::npos);
}

TEST(PlyTest, MismatchedChannelIsAnError) {
  PointCloud cloud;
  cloud.points.resize(3);
  cloud.channels["relevancy"] = {1.f};
  const absl::Status status = WritePly(cloud, "/tmp/never_written.ply");
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("relevancy"), std::string::npos);
}

}  // namespace
}  // namespace p2a
