#include "sim/renderer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <string>

#include "absl/strings/str_format.h"
#include "common/geometry/scan_planner.h"
#include "sim/ground_truth.h"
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
  const std::vector<Scenario> library = LoadBuiltinLibrary(Split::kAll).value();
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

// The two-object scene with three more blocks on the table: a black one, a white one and a
// polished-steel grey one (the library's blade colour), 8 cm cubes.
Scenario WithMaterials() {
  auto block = [](const char* name, double x, double y, double grey) {
    return absl::StrFormat(
        R"json(, {"name": "%s", "pose": {"translation": {"x": %g, "y": %g}},
                  "parts": [{"name": "block", "color": {"r": %g, "g": %g, "b": %g},
                             "primitives": [{"pose": {"translation": {"z": 0.04}},
                                             "box": {"size": {"x": 0.08, "y": 0.08, "z": 0.08}}}]}]})json",
        name, x, y, grey, grey, grey * 1.04);
  };
  const std::string extra = block("black", 0.38, 0.15, 0.05) + block("white", 0.68, -0.12, 0.9) +
                            block("steel", 0.7, 0.17, 0.75);
  return ParseScenarioJson(test_scenes::TwoObjectScenario(0.55, 0.05, 0.12, extra), "test").value();
}

// Looking straight down at the table's middle from `height` above it.
CameraPose TopDown(double height) {
  return LookAt(Vector3d(0.55, 0, height), Vector3d(0.55, 0, 0), Vector3d::UnitY());
}

// Only the given components of the D435 model.
DepthNoiseOptions Only(bool stereo, bool correlated, bool flying, bool holes) {
  DepthNoiseOptions o = DepthNoiseOptions::D435();
  if (!stereo) o.subpixel_px = 0;
  o.random_dropout = 0;
  o.edge_dropout = 0;
  o.correlated = correlated;
  o.flying_pixels = flying;
  o.material_holes = holes;
  return o;
}

// Pearson correlation of the depth errors of table pixels (u, v) and (u + du, v), pooled over
// noise draws of the same clean view.
double ErrorCorrelation(const DepthNoiseOptions& options, const RenderedView& clean, double fx,
                        int du, int draws) {
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  int n = 0;
  for (int seed = 0; seed < draws; ++seed) {
    DepthNoiseOptions o = options;
    o.seed = 1000 + seed;
    cv::Mat noisy = clean.depth.clone();
    ApplyDepthNoise(o, fx, &noisy);
    for (int v = 0; v < noisy.rows; ++v) {
      for (int u = 0; u + du < noisy.cols; ++u) {
        if (clean.labels.at<uint16_t>(v, u) != 1 || clean.labels.at<uint16_t>(v, u + du) != 1)
          continue;
        const float za = noisy.at<float>(v, u), zb = noisy.at<float>(v, u + du);
        if (za == 0 || zb == 0) continue;
        const double a = za - clean.depth.at<float>(v, u),
                     b = zb - clean.depth.at<float>(v, u + du);
        sa += a, sb += b, saa += a * a, sbb += b * b, sab += a * b;
        ++n;
      }
    }
  }
  const double ma = sa / n, mb = sb / n;
  return (sab / n - ma * mb) / std::sqrt((saa / n - ma * ma) * (sbb / n - mb * mb));
}

TEST(DepthModelTest, ErrorSpreadGrowsWithDistanceSquared) {
  const Scenario s = TwoObjects();
  const PinholeCamera camera = D435iColorCamera(320, 180).value();
  // Stereo and correlated error together, RMS over table pixels and a few draws.
  auto table_rms = [&](double height) {
    RenderOptions clean_options;
    clean_options.color = false;
    const RenderedView clean = Render(s.scene, camera, TopDown(height), clean_options).value();
    double sum2 = 0;
    int n = 0;
    for (int seed = 0; seed < 6; ++seed) {
      DepthNoiseOptions o = Only(true, true, false, false);
      o.seed = seed;
      cv::Mat noisy = clean.depth.clone();
      ApplyDepthNoise(o, camera.fx(), &noisy);
      for (int v = 0; v < noisy.rows; ++v) {
        for (int u = 0; u < noisy.cols; ++u) {
          if (clean.labels.at<uint16_t>(v, u) != 1 || noisy.at<float>(v, u) == 0) continue;
          const double e = noisy.at<float>(v, u) - clean.depth.at<float>(v, u);
          sum2 += e * e;
          ++n;
        }
      }
    }
    return std::sqrt(sum2 / n);
  };
  const double near = table_rms(0.4), far = table_rms(0.8);
  const DepthNoiseOptions o = DepthNoiseOptions::D435();
  const double subpixel = std::hypot(o.subpixel_px, o.correlated_subpixel_px);
  EXPECT_NEAR(near, 0.16 * subpixel / (camera.fx() * o.baseline_m), 0.15 * near);
  EXPECT_NEAR(far / near, 4.0, 0.5);
  // The datasheet's bound: RMS error within 2% of the distance at 2 m.
  EXPECT_LT(4 * subpixel / (camera.fx() * o.baseline_m), 0.02 * 2.0);
}

TEST(DepthModelTest, CorrelatedComponentIsSmoothAndOnlyWhereAskedFor) {
  const Scenario s = TwoObjects();
  const PinholeCamera camera = D435iColorCamera(320, 180).value();
  RenderOptions clean_options;
  clean_options.color = false;
  const RenderedView clean = Render(s.scene, camera, TopDown(0.6), clean_options).value();
  const DepthNoiseOptions correlated = Only(false, true, false, false);
  EXPECT_GT(ErrorCorrelation(correlated, clean, camera.fx(), 1, 20), 0.9);
  EXPECT_GT(ErrorCorrelation(correlated, clean, camera.fx(), 4, 20), 0.5);
  EXPECT_LT(std::abs(ErrorCorrelation(correlated, clean, camera.fx(), 150, 20)), 0.3);
  // Off: the stereo error alone is independent per pixel.
  const DepthNoiseOptions stereo = Only(true, false, false, false);
  EXPECT_LT(std::abs(ErrorCorrelation(stereo, clean, camera.fx(), 1, 5)), 0.05);
  // Both: neighbours share the correlated part of the variance, 0.05^2 / (0.05^2 + 0.08^2).
  const DepthNoiseOptions both = Only(true, true, false, false);
  EXPECT_NEAR(ErrorCorrelation(both, clean, camera.fx(), 1, 20), 0.28, 0.08);
}

// Pixels of a noisy view whose depth lies between their clean neighbourhood's nearest and
// farthest surfaces, away from both (by a fifth of the gap), where that gap is over 2 cm.
int InBetweenPixels(const cv::Mat& clean, const cv::Mat& noisy, int* off_surface_elsewhere) {
  int between = 0;
  *off_surface_elsewhere = 0;
  for (int v = 1; v + 1 < clean.rows; ++v) {
    for (int u = 1; u + 1 < clean.cols; ++u) {
      const float z = noisy.at<float>(v, u), z0 = clean.at<float>(v, u);
      if (z == 0 || z0 == 0) continue;
      float lo = z0, hi = z0;
      for (int dv = -1; dv <= 1; ++dv) {
        for (int du = -1; du <= 1; ++du) {
          const float zn = clean.at<float>(v + dv, u + du);
          if (zn > 0) lo = std::min(lo, zn), hi = std::max(hi, zn);
        }
      }
      const bool moved = std::abs(z - z0) > 0.002;
      if (!moved) continue;
      if (hi - lo > 0.02 && z > lo + 0.2 * (hi - lo) && z < hi - 0.2 * (hi - lo)) {
        ++between;
      } else if (z < lo - 0.005 || z > hi + 0.005) {
        ++*off_surface_elsewhere;
      }
    }
  }
  return between;
}

TEST(DepthModelTest, FlyingPixelsLieBetweenForegroundAndBackgroundAtEdges) {
  const Scenario s = WithMaterials();
  const PinholeCamera camera = D435iColorCamera(320, 180).value();
  RenderOptions clean_options;
  clean_options.color = false;
  const RenderedView clean = Render(s.scene, camera, TopDown(0.6), clean_options).value();
  int edges = 0;  // pixels with a valid neighbour across a jump of over 2 cm
  for (int v = 1; v + 1 < clean.depth.rows; ++v) {
    for (int u = 1; u + 1 < clean.depth.cols; ++u) {
      const float z = clean.depth.at<float>(v, u);
      for (auto [du, dv] : {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
        const float zn = clean.depth.at<float>(v + dv, u + du);
        if (z > 0 && zn > 0 && std::abs(zn - z) > 0.02) {
          ++edges;
          break;
        }
      }
    }
  }
  ASSERT_GT(edges, 200);

  cv::Mat flying = clean.depth.clone();
  DepthNoiseOptions o = Only(false, false, true, false);  // no stereo error: moved means flown
  o.seed = 3;
  ApplyDepthNoise(o, camera.fx(), &flying);
  int elsewhere = 0;
  const int between = InBetweenPixels(clean.depth, flying, &elsewhere);
  // About 0.3 of edge pixels fly, their depth uniform over the middle 80% of the gap.
  EXPECT_GT(between, 0.15 * edges);
  EXPECT_EQ(elsewhere, 0);

  cv::Mat grounded = clean.depth.clone();
  o.flying_pixels = false;
  ApplyDepthNoise(o, camera.fx(), &grounded);
  EXPECT_EQ(InBetweenPixels(clean.depth, grounded, &elsewhere), 0);
  EXPECT_EQ(elsewhere, 0);
}

TEST(DepthModelTest, DarkAndShinyPartsShowHoles) {
  const Scenario s = WithMaterials();
  const PinholeCamera camera = D435iColorCamera(320, 180).value();
  const CameraPose pose = TopDown(0.6);
  auto hole_share = [&](const DepthNoiseOptions& noise, const char* part) {
    RenderOptions options;
    options.color = false;
    options.depth_noise = noise;
    const RenderedView view = Render(s.scene, camera, pose, options).value();
    const int label = s.scene.LabelOf(part).value();
    const int pixels = cv::countNonZero(view.labels == label);
    EXPECT_GT(pixels, 100) << part;
    return static_cast<double>(cv::countNonZero((view.labels == label) & (view.depth == 0))) /
           pixels;
  };
  DepthNoiseOptions holes = Only(true, false, false, true);
  holes.seed = 4;
  const double black = hole_share(holes, "black/block"), white = hole_share(holes, "white/block");
  const double steel = hole_share(holes, "steel/block"), lid = hole_share(holes, "crate/lid");
  EXPECT_NEAR(black, holes.dark_hole_probability, 0.1);
  EXPECT_NEAR(steel, holes.specular_hole_probability, 0.1);
  EXPECT_LT(white, 0.02);
  EXPECT_LT(lid, 0.02);  // saturated blue: neither dark nor metal
  DepthNoiseOptions none = holes;
  none.material_holes = false;
  EXPECT_LT(hole_share(none, "black/block"), 0.02);
  EXPECT_LT(hole_share(none, "steel/block"), 0.02);

  EXPECT_TRUE(LooksSpecular(s.scene.PartOfLabel(s.scene.LabelOf("steel/block").value()).style));
  EXPECT_FALSE(LooksSpecular(s.scene.PartOfLabel(s.scene.LabelOf("white/block").value()).style));
  // The library's metal parts are specular, its white ceramics are not.
  const Scenario breakfast = LoadBuiltinScenario("breakfast_table").value();
  auto style = [&](const char* part) {
    return breakfast.scene.PartOfLabel(breakfast.scene.LabelOf(part).value()).style;
  };
  EXPECT_TRUE(LooksSpecular(style("spoon/bowl")));
  EXPECT_TRUE(LooksSpecular(style("butter_knife/blade")));
  EXPECT_FALSE(LooksSpecular(style("plate/dish")));
  EXPECT_FALSE(LooksSpecular(style("red_mug/body")));
}

TEST(DepthModelTest, D435ModelIsSeededAndDescribed) {
  const Scenario s = WithMaterials();
  const PinholeCamera camera = D435iColorCamera(160, 90).value();
  RenderOptions a;
  a.color = false;
  a.depth_noise = DepthNoiseOptions::D435();
  a.depth_noise.seed = 5;
  RenderOptions b = a;
  b.depth_noise.seed = 6;
  a.threads = 1;
  const cv::Mat d1 = Render(s.scene, camera, TopDown(0.6), a).value().depth;
  a.threads = 3;
  const cv::Mat d2 = Render(s.scene, camera, TopDown(0.6), a).value().depth;
  const cv::Mat d3 = Render(s.scene, camera, TopDown(0.6), b).value().depth;
  EXPECT_EQ(cv::norm(d1, d2, cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(d1, d3, cv::NORM_INF), 0);
  EXPECT_NE(a.depth_noise.Describe().find("flying"), std::string::npos);
  EXPECT_EQ(DepthNoiseOptions().Describe(), "exact depth");
}

TEST(RenderScanTest, ReportsNoisyPosesAndKeepsTheTrueOnes) {
  const Scenario s = TwoObjects();
  const PinholeCamera camera = D435iColorCamera(64, 36).value();
  ScanNoiseOptions exact;
  const SimulatedScan plain = RenderScan(s, camera, 4, exact, 0).value();
  ASSERT_EQ(plain.frames.size(), 4u);
  ASSERT_EQ(plain.true_poses.size(), 4u);
  ScanNoiseOptions noisy;
  noisy.pose.enabled = true;
  const SimulatedScan scan = RenderScan(s, camera, 4, noisy, 9).value();
  PoseNoiseOptions used = noisy.pose;
  used.seed = 9;
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_TRUE(plain.frames[i].pose.X_WC().IsApprox(plain.true_poses[i].X_WC(), 0));
    EXPECT_TRUE(scan.true_poses[i].X_WC().IsApprox(plain.true_poses[i].X_WC(), 0));
    // Rendered at the true pose: the same image as without pose noise.
    EXPECT_EQ(cv::norm(scan.frames[i].depth, plain.frames[i].depth, cv::NORM_INF), 0);
    EXPECT_TRUE(scan.frames[i].pose.X_WC().IsApprox(
        ReportedCameraPose(scan.true_poses[i], static_cast<int>(i), used).X_WC(), 0));
    const double moved = scan.frames[i].pose.X_WC().DistanceTo(scan.true_poses[i].X_WC());
    EXPECT_GT(moved, 1e-4);
    EXPECT_LT(moved, 0.006);
  }
}

}  // namespace
}  // namespace p2a::sim
