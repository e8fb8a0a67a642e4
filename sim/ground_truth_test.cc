#include "sim/ground_truth.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "common/geometry/scan_planner.h"
#include "sim/scenario.h"

namespace p2a::sim {
namespace {

using Eigen::Vector3d;

TEST(GroundTruthTest, SurfaceSamplesLieOnThePartAndOutsideTheRestOfItsObject) {
  const Scenario s = LoadBuiltinScenario("desk_markers").value();
  const int handle = s.scene.LabelOf("red_mug/handle").value();
  const int body = s.scene.LabelOf("red_mug/body").value();
  const std::vector<Vector3d> points = SamplePartSurface(s.scene, handle, 500, 9);
  ASSERT_EQ(points.size(), 500u);
  const PlacedPrimitive& body_prim =
      s.scene.primitives()[s.scene.PartOfLabel(body).primitive_indices[0]];
  for (const Vector3d& p : points) {
    EXPECT_LT(DistanceToPart(s.scene, handle, p), 1e-9);
    // The handle's ends are buried in the mug's body; no sample comes from there.
    EXPECT_GT(SignedDistance(body_prim.shape, body_prim.X_PW * p), -1e-6);
  }
  EXPECT_EQ(SamplePartSurface(s.scene, handle, 500, 9), points);
  EXPECT_NE(SamplePartSurface(s.scene, handle, 500, 10), points);
  EXPECT_TRUE(SamplePartSurface(s.scene, 999, 5, 1).empty());
}

TEST(GroundTruthTest, VisibilityCountsAndMasksAgree) {
  const Scenario s = LoadBuiltinScenario("desk_markers").value();
  const PinholeCamera camera = D435iColorCamera(160, 90).value();
  const CameraPose pose = PlanScan(ScanOptions()).value()[3];
  const ViewGroundTruth view = ViewGroundTruth::Compute(s.scene, camera, pose).value();
  const int body = s.scene.LabelOf("green_marker/body").value();
  const int cap = s.scene.LabelOf("green_marker/cap").value();
  // The marker stands in a solid mug: most of its body is hidden, its cap is in the open.
  EXPECT_GT(view.VisibleFraction(body), 0.0);
  EXPECT_LT(view.VisibleFraction(body), 0.5);
  EXPECT_NEAR(view.VisibleFraction(cap), 1.0, 1e-9);
  for (int label = 1; label < s.scene.num_labels(); ++label) {
    const cv::Mat mask = PartMask(s.scene, label, camera, pose).value();
    EXPECT_EQ(cv::countNonZero(mask), view.unoccluded_pixels(label)) << s.scene.LabelName(label);
    EXPECT_EQ(cv::countNonZero(view.labels() == label), view.visible_pixels(label));
    EXPECT_LE(view.visible_pixels(label), view.unoccluded_pixels(label));
    // PixelOnPart is one pixel of the mask.
    for (int v = 0; v < camera.height(); v += 7) {
      for (int u = 0; u < camera.width(); u += 7) {
        ASSERT_EQ(PixelOnPart(s.scene, label, camera, pose, Eigen::Vector2d(u + 0.3, v - 0.2)),
                  mask.at<uint8_t>(v, u) != 0);
      }
    }
  }
  EXPECT_FALSE(PixelOnPart(s.scene, body, camera, pose, Eigen::Vector2d(-1, 5)));
  EXPECT_FALSE(PartMask(s.scene, 0, camera, pose).ok());
}

}  // namespace
}  // namespace p2a::sim
