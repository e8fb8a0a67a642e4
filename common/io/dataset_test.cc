// Loaders against the real captures of ../shared/data: the loaded poses must make the depth of
// one view agree with another's, and the inverted convention must not.
#include "common/io/dataset.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>

#include "absl/strings/str_format.h"
#include "common/geometry/depth_reprojection.h"
#include "common/io/nerfstudio.h"
#include "common/testing/test_data.h"

namespace p2a {
namespace {

// The same frame with its pose read the other way round (as world-to-camera).
PosedFrame WithInvertedConvention(PosedFrame frame) {
  frame.pose = CameraPose::FromCameraFromWorld(frame.pose.X_WC());
  return frame;
}

struct Pair {
  double median_m;
  double inverted_median_m;
};

Pair ReprojectPair(const Dataset& dataset, std::string_view a, std::string_view b) {
  absl::StatusOr<PosedFrame> source = dataset.Load(a), target = dataset.Load(b);
  EXPECT_TRUE(source.ok() && target.ok());
  absl::StatusOr<ReprojectionStats> right = ReprojectDepth(*source, *target);
  absl::StatusOr<ReprojectionStats> wrong =
      ReprojectDepth(WithInvertedConvention(*source), WithInvertedConvention(*target));
  EXPECT_TRUE(right.ok()) << right.status();
  EXPECT_GT(right->compared, 5000u);
  std::printf("%s -> %s: median |dz| %.2f mm over %zu pixels; inverted: %s\n",
              std::string(a).c_str(), std::string(b).c_str(), right->median_abs_dz_m * 1e3,
              right->compared,
              wrong.ok() ? absl::StrFormat("%.1f mm", wrong->median_abs_dz_m * 1e3).c_str()
                         : "lands on no valid pixel");
  // An inverted convention either lands nowhere or lands far off.
  return {right->median_abs_dz_m, wrong.ok() ? wrong->median_abs_dz_m : INFINITY};
}

TEST(DatasetTest, SevenScenesPosesReproject) {
  P2A_REQUIRE_DATA(dir, "sevenscenes_tsdf_fusion/data");
  absl::StatusOr<Dataset> dataset = Dataset::Open(dir);
  ASSERT_TRUE(dataset.ok()) << dataset.status();
  EXPECT_EQ(dataset->format(), DatasetFormat::kTsdfFusion);
  EXPECT_EQ(dataset->size(), 74u);
  EXPECT_EQ(dataset->frames()[0].camera.fx(), 585);
  const Pair pair = ReprojectPair(*dataset, "frame-000150", "frame-000160");
  EXPECT_LT(pair.median_m, 0.015);
  EXPECT_GT(pair.inverted_median_m, 0.1);
}

TEST(DatasetTest, ApcPosesReproject) {
  P2A_REQUIRE_DATA(dir, "apc_tabletop_tsdf_fusion/sample");
  absl::StatusOr<Dataset> dataset = Dataset::Open(dir);
  ASSERT_TRUE(dataset.ok()) << dataset.status();
  EXPECT_EQ(dataset->size(), 25u);
  EXPECT_NEAR(dataset->frames()[0].camera.cx(), 298.443, 1e-3);
  EXPECT_TRUE(dataset->frames()[0].pose.X_WC().IsApprox(RigidTransform(), 1e-6));
  const Pair pair = ReprojectPair(*dataset, "frame-000015", "frame-000019");
  EXPECT_LT(pair.median_m, 0.005);
  EXPECT_GT(pair.inverted_median_m, 0.02);
  EXPECT_LT(ReprojectPair(*dataset, "frame-000015", "frame-000111").median_m, 0.008);
}

TEST(DatasetTest, RedwoodLoadsWithOdometryPoses) {
  P2A_REQUIRE_DATA(dir, "open3d_sample_redwood_rgbd");
  absl::StatusOr<Dataset> dataset = Dataset::Open(dir);
  ASSERT_TRUE(dataset.ok()) << dataset.status();
  EXPECT_EQ(dataset->format(), DatasetFormat::kRedwood);
  ASSERT_EQ(dataset->size(), 5u);
  EXPECT_EQ(dataset->frames()[0].camera.cx(), 319.5);
  EXPECT_TRUE(dataset->frames()[0].pose.position_W().isApprox(Eigen::Vector3d(2, 2, -0.3)));
  const Pair pair = ReprojectPair(*dataset, "00000", "00001");
  EXPECT_LT(pair.median_m, 0.02);
  EXPECT_LT(pair.median_m * 3, pair.inverted_median_m);
}

TEST(DatasetTest, BlenderLegoSubset) {
  P2A_REQUIRE_DATA(dir, "nerf_synthetic_lego_subset");
  EXPECT_EQ(Dataset::Open(dir).status().code(), absl::StatusCode::kNotFound);  // 90 absent
  DatasetOpenOptions options;
  options.skip_missing_frames = true;
  absl::StatusOr<Dataset> dataset = Dataset::Open(dir, options);
  ASSERT_TRUE(dataset.ok()) << dataset.status();
  ASSERT_EQ(dataset->size(), 10u);
  EXPECT_FALSE(dataset->has_depth());
  const FrameRecord& r0 = dataset->frames()[0];
  EXPECT_EQ(r0.id, "r_0");
  EXPECT_NEAR(r0.camera.fx(), 1111.11, 0.01);
  EXPECT_NEAR(r0.camera.cx(), 399.5, 1e-6);
  // Blender cameras orbit the object at the origin and look at it.
  const CameraPose& pose = r0.pose;
  EXPECT_GT(pose.forward_W().dot((-pose.position_W()).normalized()), 0.95);
  absl::StatusOr<PosedFrame> frame = dataset->Load(0);
  ASSERT_TRUE(frame.ok());
  EXPECT_EQ(frame->color.type(), CV_8UC3);
  EXPECT_EQ(frame->color.at<cv::Vec3b>(0, 0), cv::Vec3b(255, 255, 255));  // alpha onto white
}

TEST(DatasetTest, NerfstudioExportRoundTrip) {
  P2A_REQUIRE_DATA(dir, "apc_tabletop_tsdf_fusion/sample");
  absl::StatusOr<Dataset> source = Dataset::Open(dir);
  ASSERT_TRUE(source.ok());
  std::vector<PosedFrame> frames;
  for (size_t i : {0, 1}) frames.push_back(*source->Load(i));
  const std::filesystem::path out = std::filesystem::temp_directory_path() / "p2a_ns_export";
  std::filesystem::remove_all(out);
  ASSERT_TRUE(WriteNerfstudioDataset(frames, out).ok());
  absl::StatusOr<Dataset> back = Dataset::Open(out);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->format(), DatasetFormat::kNerfstudio);
  ASSERT_EQ(back->size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const PosedFrame loaded = *back->Load(i);
    EXPECT_EQ(loaded.id, frames[i].id);
    EXPECT_TRUE(loaded.pose.X_WC().IsApprox(frames[i].pose.X_WC(), 1e-6));
    EXPECT_NEAR(loaded.camera.cx(), frames[i].camera.cx(), 1e-4);
    EXPECT_NEAR(loaded.camera.fy(), frames[i].camera.fy(), 1e-4);
    EXPECT_EQ(cv::norm(loaded.color, frames[i].color, cv::NORM_INF), 0);
    EXPECT_LE(cv::norm(loaded.depth, frames[i].depth, cv::NORM_INF), 0.0005);
  }
  const Pair pair = ReprojectPair(*back, frames[0].id, frames[1].id);
  EXPECT_LT(pair.median_m, 0.005);
  std::filesystem::remove_all(out);
}

TEST(DatasetTest, ErrorsNameThePath) {
  absl::StatusOr<Dataset> missing = Dataset::Open("/nonexistent/folder");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("/nonexistent/folder"), std::string::npos);
  const std::filesystem::path empty = std::filesystem::temp_directory_path() / "p2a_empty_ds";
  std::filesystem::create_directories(empty);
  EXPECT_EQ(Dataset::Open(empty).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(ParseDatasetFormat("colmap").ok());
  EXPECT_EQ(*ParseDatasetFormat("redwood"), DatasetFormat::kRedwood);
}

}  // namespace
}  // namespace p2a
