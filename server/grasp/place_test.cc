// Place poses on an analytic scene: a table with a box on it, and a place region that covers
// both the box's top edge and the table beside it.
#include "server/grasp/place.h"

#include <gtest/gtest.h>

namespace p2a::grasp {
namespace {

using Eigen::Vector3d;

constexpr double kSpacing = 0.002;

// The table at z = 0 with a 6 cm cube (its top and sides) at (0.55, 0); relevancy 1 within
// `radius` of `centre` (horizontally), 0 elsewhere.
PointCloud Scene(const Eigen::Vector2d& centre, double radius) {
  PointCloud cloud;
  std::vector<float>& relevancy = cloud.channels["relevancy_0"];
  auto add = [&](const Vector3d& p) {
    cloud.points.push_back(p.cast<float>());
    relevancy.push_back((p.head<2>() - centre).norm() < radius ? 1.f : 0.f);
  };
  const double lo = -0.03, hi = 0.03;
  for (double x = 0.4; x <= 0.7; x += kSpacing) {
    for (double y = -0.15; y <= 0.15; y += kSpacing) {
      const bool under = x > 0.55 + lo && x < 0.55 + hi && y > lo && y < hi;
      add({x, y, under ? 0.06 : 0.0});  // table, or the cube's top
    }
  }
  for (double z = 0; z < 0.06; z += kSpacing) {
    for (double s = lo; s <= hi; s += kSpacing) {
      add({0.55 + lo, s, z});
      add({0.55 + hi, s, z});
      add({0.55 + s, lo, z});
      add({0.55 + s, hi, z});
    }
  }
  return cloud;
}

PlaceRequest Request() {
  PlaceRequest request;
  request.relevancy_channel = "relevancy_0";
  request.workspace_W = Eigen::AlignedBox3d(Vector3d(0.3, -0.25, 0), Vector3d(0.8, 0.25, 0.3));
  return request;
}

TEST(PlaceTest, SpotsAreFlatFreeAndNeverStraddleTheCube) {
  // The region reaches from the cube's middle 7 cm out along +y over the table.
  const PointCloud cloud = Scene({0.55, 0.05}, 0.05);
  PlaceOptions options;
  options.footprint_radius_m = 0.02;
  absl::StatusOr<PlaceResult> result = FindPlacePoses(cloud, Request(), options);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->poses.empty()) << result->empty_reason;
  int on_table = 0;
  for (const PlacePose& pose : result->poses) {
    EXPECT_LT(pose.tilt_rad, options.max_tilt_rad);
    const Eigen::Vector2d p = pose.spot_W.head<2>();
    if (pose.spot_W.z() < 0.03) {
      // On the table, the footprint off the cube (its sides at |x - 0.55|, |y| = 0.03).
      ++on_table;
      EXPECT_NEAR(pose.spot_W.z(), 0, 0.002);
      const Eigen::Vector2d nearest(std::clamp(p.x(), 0.52, 0.58), std::clamp(p.y(), -0.03, 0.03));
      EXPECT_GE((p - nearest).norm(), options.footprint_radius_m - 0.004) << p.transpose();
    } else {
      // On the cube, the footprint within its top.
      EXPECT_NEAR(pose.spot_W.z(), 0.06, 0.002);
      EXPECT_LE(std::abs(p.x() - 0.55), 0.03 - options.footprint_radius_m + 0.004);
      EXPECT_LE(std::abs(p.y()), 0.03 - options.footprint_radius_m + 0.004);
    }
    EXPECT_FLOAT_EQ(pose.relevancy, 1.f);
    // Release straight down, the held object's bottom just above the spot.
    EXPECT_TRUE(pose.X_WG.rotation().col(0).isApprox(-Vector3d::UnitZ(), 1e-6));
    EXPECT_NEAR(pose.X_WG.translation().z() - pose.spot_W.z(),
                options.grasp_height_m + options.release_gap_m, 1e-9);
    EXPECT_GT(pose.robot.X_WT_pregrasp.translation().z(), pose.robot.X_WT.translation().z());
  }
  EXPECT_GT(on_table, 0);
  for (size_t i = 0; i < result->poses.size(); ++i) {
    for (size_t j = 0; j < i; ++j) {
      EXPECT_GE((result->poses[i].spot_W - result->poses[j].spot_W).norm(), options.spacing_m);
    }
  }
}

TEST(PlaceTest, OnlyTheCubeTopRelevantGivesSpotsOnIt) {
  const PointCloud cloud = Scene({0.55, 0.0}, 0.025);  // only the cube's top is relevant
  PlaceOptions options;
  options.footprint_radius_m = 0.02;
  absl::StatusOr<PlaceResult> result = FindPlacePoses(cloud, Request(), options);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->poses.empty()) << result->empty_reason;
  for (const PlacePose& pose : result->poses) EXPECT_NEAR(pose.spot_W.z(), 0.06, 0.002);
}

TEST(PlaceTest, NoRoomCarriesTheReasonAndBadInputNamesTheField) {
  const PointCloud cloud = Scene({0.55, 0.0}, 0.025);
  PlaceOptions options;
  options.footprint_radius_m = 0.05;  // wider than the cube's top
  absl::StatusOr<PlaceResult> result = FindPlacePoses(cloud, Request(), options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->poses.empty());
  EXPECT_NE(result->empty_reason.find("no free, flat, reachable spot"), std::string::npos)
      << result->empty_reason;

  PlaceRequest far = Request();
  far.base_W = Vector3d(-1, 0, 0);
  result = FindPlacePoses(cloud, far, {});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->poses.empty());
  EXPECT_NE(result->empty_reason.find("out of reach"), std::string::npos);

  PlaceRequest wrong = Request();
  wrong.relevancy_channel = "relevancy_3";
  EXPECT_NE(FindPlacePoses(cloud, wrong, {}).status().message().find("relevancy_3"),
            std::string::npos);
  options.voxel_size_m = -1;
  EXPECT_NE(
      FindPlacePoses(cloud, Request(), options).status().message().find("options.voxel_size_m"),
      std::string::npos);
}

}  // namespace
}  // namespace p2a::grasp
