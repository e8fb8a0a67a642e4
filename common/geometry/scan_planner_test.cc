#include "common/geometry/scan_planner.h"

#include <gtest/gtest.h>

#include <cmath>

namespace p2a {
namespace {

using Eigen::Vector3d;

TEST(ScanPlannerTest, ViewsLieOnTheCapAndLookAtTheTarget) {
  const ScanOptions o;
  for (const auto& views : {PlanScan(o).value(), PlanEvaluationViews(o).value()}) {
    ASSERT_EQ(views.size(), 10u);
    for (const CameraPose& view : views) {
      const Vector3d offset = view.position_W() - o.target_W;
      EXPECT_GE(offset.norm(), o.min_radius_m - 1e-9);
      EXPECT_LE(offset.norm(), o.max_radius_m + 1e-9);
      const double elevation = std::asin(offset.z() / offset.norm());
      EXPECT_GE(elevation, o.min_elevation_rad - 1e-9);
      EXPECT_LE(elevation, o.max_elevation_rad + 1e-9);
      // Within the azimuth arc around the robot side.
      const double azimuth = std::atan2(offset.y(), offset.x());
      EXPECT_LE(std::abs(std::remainder(azimuth - o.azimuth_center_rad, 2 * M_PI)),
                0.5 * o.azimuth_span_rad + 1e-9);
      EXPECT_GT(view.forward_W().dot(-offset.normalized()), 1 - 1e-9);
      // Image "down" points down in the world: the camera is upright.
      EXPECT_LT(view.X_WC().rotation().col(1).z(), 0);
    }
  }
}

TEST(ScanPlannerTest, DeterministicAndHeldOutViewsDiffer) {
  const ScanOptions o;
  const std::vector<CameraPose> a = PlanScan(o).value(), b = PlanScan(o).value();
  const std::vector<CameraPose> held_out = PlanEvaluationViews(o).value();
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(a[i].X_WC().IsApprox(b[i].X_WC()));
    for (const CameraPose& h : held_out) {
      EXPECT_GT((h.position_W() - a[i].position_W()).norm(), 0.02);
    }
  }
}

TEST(ScanPlannerTest, BadOptionsAreNamed) {
  ScanOptions o;
  o.num_views = 0;
  EXPECT_NE(PlanScan(o).status().message().find("num_views"), std::string::npos);
  o = ScanOptions();
  o.min_radius_m = 0.7;
  EXPECT_NE(PlanScan(o).status().message().find("min_radius_m"), std::string::npos);
  o = ScanOptions();
  o.max_elevation_rad = M_PI / 2;
  EXPECT_NE(PlanEvaluationViews(o).status().message().find("elevation"), std::string::npos);
}

TEST(ScanPlannerTest, D435iCamera) {
  const PinholeCamera camera = D435iColorCamera().value();
  EXPECT_EQ(camera.width(), 640);
  EXPECT_EQ(camera.height(), 360);
  EXPECT_NEAR(camera.HorizontalFov() * 180 / M_PI, 69.4, 1e-3);
  EXPECT_NEAR(2 * std::atan(0.5 * camera.height() / camera.fy()) * 180 / M_PI, 42.5, 0.5);
  EXPECT_FALSE(D435iColorCamera(0, 360).ok());
}

TEST(ScanPlannerTest, WorkspaceTarget) {
  const ScanOptions o = ScanOptionsForWorkspace(Vector3d(0.3, -0.25, 0), Vector3d(0.8, 0.25, 0.3));
  EXPECT_TRUE(o.target_W.isApprox(Vector3d(0.55, 0, 0.06)));
}

}  // namespace
}  // namespace p2a
