#include "sim/renderer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/core.hpp>

#include "sim/ground_truth.h"
#include "sim/scan_planner.h"
#include "sim/scenario.h"
#include "sim/test_scenes.h"

namespace p2a::sim {
namespace {

using Eigen::Vector3d;

Scenario TwoObjects() {
  return ParseScenarioJson(test_scenes::TwoObjectScenario(), "test").value();
}

PinholeCamera SmallCamera() { return D435iColorCamera(160, 90).value(); }

// Ray length along a unit direction to the first hit, infinity for none.
double SphereDistance(const Vector3d& o, const Vector3d& d, const Vector3d& c, double r) {
  const Vector3d oc = o - c;
  const double b = oc.dot(d), disc = b * b - (oc.dot(oc) - r * r);
  if (disc < 0) return std::numeric_limits<double>::infinity();
  const double t = -b - std::sqrt(disc);
  return t > 0 ? t : std::numeric_limits<double>::infinity();
}

double BoxDistance(const Vector3d& o, const Vector3d& d, const Vector3d& lo, const Vector3d& hi) {
  double t0 = 0, t1 = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    double a = (lo[i] - o[i]) / d[i], b = (hi[i] - o[i]) / d[i];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  return t0 <= t1 && t0 > 0 ? t0 : std::numeric_limits<double>::infinity();
}

TEST(RendererTest, DepthEqualsAnalyticRayPrimitiveDistances) {
  const Scenario s = TwoObjects();
  const PinholeCamera camera = SmallCamera();
  const CameraPose pose =
      LookAt(Vector3d(0.25, -0.35, 0.4), Vector3d(0.5, -0.02, 0.03), Vector3d::UnitZ());
  const RenderedView view = Render(s.scene, camera, pose).value();
  int compared = 0, disagreements = 0;
  for (int v = 0; v < camera.height(); ++v) {
    for (int u = 0; u < camera.width(); ++u) {
      const Vector3d d_C = camera.Ray(Eigen::Vector2d(u, v));  // unit length
      const Vector3d d_W = pose.X_WC().rotation() * d_C, o_W = pose.position_W();
      double t = SphereDistance(o_W, d_W, Vector3d(0.45, -0.12, 0.04), 0.04);
      t = std::min(t, BoxDistance(o_W, d_W, Vector3d(0.49, -0.01, 0), Vector3d(0.61, 0.11, 0.12)));
      t = std::min(t, BoxDistance(o_W, d_W, Vector3d(0.05, -0.45, -0.04), Vector3d(1.05, 0.45, 0)));
      const float depth = view.depth.at<float>(v, u);
      if (std::isinf(t) != (depth == 0)) {
        ++disagreements;  // a ray grazing an edge, decided differently by rounding
        continue;
      }
      if (std::isinf(t)) continue;
      ++compared;
      // z-depth, not ray length: the hit's z in the camera frame.
      EXPECT_NEAR(depth, t * d_C.z(), 1e-5) << u << "," << v;
    }
  }
  EXPECT_GT(compared, camera.width() * camera.height() / 2);
  EXPECT_LE(disagreements, 3);
}

TEST(RendererTest, LabelledPixelsLieOnTheirPartsInEveryLibraryScene) {
  const PinholeCamera camera = SmallCamera();
  const std::vector<Scenario> library = LoadBuiltinLibrary().value();
  for (const Scenario& s : library) {
    ScanOptions scan =
        ScanOptionsForWorkspace(s.scene.workspace_W().min(), s.scene.workspace_W().max());
    scan.num_views = 3;
    const std::vector<CameraPose> poses = PlanScan(scan).value();
    for (const CameraPose& pose : poses) {
      const RenderedView view = Render(s.scene, camera, pose).value();
      int checked = 0;
      for (int v = 0; v < camera.height(); ++v) {
        for (int u = 0; u < camera.width(); ++u) {
          const int label = view.labels.at<uint16_t>(v, u);
          const float depth = view.depth.at<float>(v, u);
          ASSERT_EQ(label == 0, depth == 0);
          if (label == 0) continue;
          const Vector3d p_W = pose.CameraToWorld(camera.Unproject(Eigen::Vector2d(u, v), depth));
          ASSERT_LT(DistanceToPart(s.scene, label, p_W), 1e-3)
              << s.name() << " " << s.scene.LabelName(label) << " at " << u << "," << v;
          ++checked;
        }
      }
      EXPECT_GT(checked, 0);
    }
  }
}

TEST(RendererTest, DeterministicAndIndependentOfThreads) {
  const Scenario s = LoadBuiltinScenario("desk_markers").value();
  const PinholeCamera camera = SmallCamera();
  const CameraPose pose = PlanScan(ScanOptions()).value()[2];
  RenderOptions one, two;
  one.threads = 1;
  two.threads = 2;
  one.depth_noise.enabled = two.depth_noise.enabled = true;
  const RenderedView a = Render(s.scene, camera, pose, one).value();
  const RenderedView b = Render(s.scene, camera, pose, two).value();
  EXPECT_EQ(cv::norm(a.color, b.color, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(a.depth, b.depth, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(a.labels, b.labels, cv::NORM_INF), 0);
  EXPECT_EQ(a.color.type(), CV_8UC3);
  EXPECT_EQ(a.depth.type(), CV_32FC1);
  EXPECT_EQ(a.labels.type(), CV_16UC1);
}

TEST(RendererTest, ColourShowsLightAndTexture) {
  const Scenario s = TwoObjects();
  const PinholeCamera camera = SmallCamera();
  const CameraPose pose = PlanScan(ScanOptions()).value()[4];
  const RenderedView view = Render(s.scene, camera, pose).value();
  // The table is not one flat colour: wood rings and grain vary it.
  cv::Scalar mean, stddev;
  cv::meanStdDev(view.color, mean, stddev, view.labels == 1);
  EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 10);
}

TEST(RendererTest, OnlyLabelRendersThePartAlone) {
  const Scenario s = LoadBuiltinScenario("desk_markers").value();
  const PinholeCamera camera = SmallCamera();
  const int label = s.scene.LabelOf("green_marker/body").value();
  const std::vector<CameraPose> poses = PlanScan(ScanOptions()).value();
  for (const CameraPose& pose : poses) {
    const RenderedView all = Render(s.scene, camera, pose).value();
    const cv::Mat alone = PartMask(s.scene, label, camera, pose).value();
    // The marker stands inside a solid mug: every seen pixel is in its mask, and its mask holds
    // pixels hidden by the mug.
    EXPECT_EQ(cv::countNonZero((all.labels == label) & ~alone), 0);
    EXPECT_GT(cv::countNonZero(alone), cv::countNonZero(all.labels == label));
  }
  RenderOptions bad;
  bad.only_label = s.scene.num_labels();
  EXPECT_FALSE(Render(s.scene, camera, PlanScan(ScanOptions()).value()[0], bad).ok());
}

TEST(RendererTest, DepthNoiseIsSeededAndGrowsWithDistanceSquared) {
  const Scenario s = TwoObjects();
  const PinholeCamera camera = D435iColorCamera(320, 180).value();
  auto table_error = [&](double height, uint64_t seed, double* dropout) {
    const CameraPose pose =
        LookAt(Vector3d(0.55, -0.2, height), Vector3d(0.55, -0.2, 0), Vector3d::UnitY());
    RenderOptions clean_options;
    clean_options.color = false;
    RenderOptions noisy_options = clean_options;
    noisy_options.depth_noise.enabled = true;
    noisy_options.depth_noise.seed = seed;
    const RenderedView clean = Render(s.scene, camera, pose, clean_options).value();
    const RenderedView noisy = Render(s.scene, camera, pose, noisy_options).value();
    double sum2 = 0;
    int n = 0, dropped = 0, valid = 0;
    for (int v = 0; v < camera.height(); ++v) {
      for (int u = 0; u < camera.width(); ++u) {
        if (clean.labels.at<uint16_t>(v, u) != 1) continue;  // the flat table only
        ++valid;
        const float z = noisy.depth.at<float>(v, u);
        if (z == 0) {
          ++dropped;
          continue;
        }
        const double e = z - clean.depth.at<float>(v, u);
        sum2 += e * e;
        ++n;
      }
    }
    *dropout = static_cast<double>(dropped) / valid;
    return std::sqrt(sum2 / n);
  };
  double dropout_near, dropout_far;
  const double near = table_error(0.4, 1, &dropout_near);
  const double far = table_error(0.8, 1, &dropout_far);
  // sigma = z^2 * subpixel / (f * baseline); doubling z quadruples it.
  const DepthNoiseOptions o;
  EXPECT_NEAR(near, 0.16 * o.subpixel_px / (camera.fx() * o.baseline_m), 0.05 * near);
  EXPECT_NEAR(far / near, 4.0, 0.3);
  EXPECT_GT(dropout_near, 0.5 * o.random_dropout);
  EXPECT_LT(dropout_near, 0.1);

  const CameraPose pose = PlanScan(ScanOptions()).value()[0];
  RenderOptions a;
  a.depth_noise.enabled = true;
  a.depth_noise.seed = 5;
  RenderOptions b = a;
  b.depth_noise.seed = 6;
  const cv::Mat d1 = Render(s.scene, camera, pose, a).value().depth;
  const cv::Mat d2 = Render(s.scene, camera, pose, a).value().depth;
  const cv::Mat d3 = Render(s.scene, camera, pose, b).value().depth;
  EXPECT_EQ(cv::norm(d1, d2, cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(d1, d3, cv::NORM_INF), 0);
}

}  // namespace
}  // namespace p2a::sim
