// The support plane: a rendered, fused table moved to a tilted, raised pose (and into a camera's
// frame) is found to a fraction of a degree and a few millimetres with its objects on it; a box
// top larger than the table around it is not taken for the table; a cloud without a plane falls
// back to the workspace floor; the real APC capture's table is found in its camera frame; and
// the grasp and place stages keep to the estimated table.
#include "server/grasp/support_plane.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <random>

#include "common/geometry/scan_planner.h"
#include "common/io/dataset.h"
#include "common/testing/test_data.h"
#include "server/field/tsdf/rgbd_field.h"
#include "server/grasp/grasp_generator.h"
#include "server/grasp/grasp_test_util.h"
#include "server/grasp/place.h"
#include "sim/renderer.h"
#include "sim/scenario.h"
#include "sim/world.h"

namespace p2a::grasp {
namespace {

using Eigen::Vector3d;

constexpr double kDeg = M_PI / 180;
using testing::Scan;
using testing::ScannedScene;
using testing::ScanScenario;

// A scan moved rigidly by X (cloud, normals, cameras), its true table with it, and a loose
// workspace: the moved box grown by 6 cm on every side, so its floor is no table.
struct Moved {
  PointCloud cloud;
  std::vector<Vector3d> viewpoints_W;
  Plane table;
  Eigen::AlignedBox3d workspace_W;
};

Moved Move(const ScannedScene& scan, const Eigen::Isometry3d& X) {
  Moved m;
  m.cloud = scan.cloud;
  for (Eigen::Vector3f& p : m.cloud.points) p = (X * p.cast<double>()).cast<float>();
  for (Eigen::Vector3f& n : m.cloud.normals) n = (X.linear() * n.cast<double>()).cast<float>();
  for (const Vector3d& v : scan.viewpoints_W) m.viewpoints_W.push_back(X * v);
  const Plane& table = scan.scenario.scene.table_plane();
  m.table = Plane::Through(X * table.Project(Vector3d::Zero()), X.linear() * table.normal);
  const Eigen::AlignedBox3d& box = scan.scenario.scene.workspace_W();
  for (int corner = 0; corner < 8; ++corner) {
    m.workspace_W.extend(X * box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(corner)));
  }
  m.workspace_W.min() -= Vector3d::Constant(0.06);
  m.workspace_W.max() += Vector3d::Constant(0.06);
  return m;
}

// 2 degrees about a horizontal axis through the workspace's centre, then 4 cm up: a tilted,
// raised table.
Eigen::Isometry3d TiltAndRaise(const ScannedScene& scan) {
  const Vector3d c = scan.scenario.scene.workspace_W().center();
  return Eigen::Translation3d(c + Vector3d(0, 0, 0.04)) *
         Eigen::AngleAxisd(2 * kDeg, Vector3d(1, 0.6, 0).normalized()) * Eigen::Translation3d(-c);
}

double AngleDeg(const Vector3d& a, const Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
}

SupportPlane Estimate(const Moved& m) {
  SupportPlaneRequest request;
  request.workspace_W = m.workspace_W;
  request.viewpoints_W = m.viewpoints_W;
  SupportPlane s = EstimateSupportPlane(m.cloud, request);
  std::printf("%zu points: normal (%.4f, %.4f, %.4f), %lld inliers, rms %.2f mm, %.1f ms, %s\n",
              m.cloud.size(), s.plane.normal.x(), s.plane.normal.y(), s.plane.normal.z(),
              static_cast<long long>(s.inliers), s.rms_m * 1e3, s.runtime_ms, s.source.c_str());
  return s;
}

TEST(SupportPlaneTest, FindsATiltedRaisedTableUnderItsObjects) {
  for (const std::string name : {"sharp_tools", "desk_markers"}) {
    const ScannedScene& scan = Scan(name);
    const Moved m = Move(scan, TiltAndRaise(scan));
    const SupportPlane s = Estimate(m);
    EXPECT_FALSE(s.fallback) << name << ": " << s.source;
    EXPECT_EQ(s.source, "ransac") << name;
    EXPECT_LT(AngleDeg(s.plane.normal, m.table.normal), 0.5) << name;
    const Vector3d c = m.workspace_W.center();
    EXPECT_NEAR(s.plane.ZAt(c.x(), c.y()), m.table.ZAt(c.x(), c.y()), 0.003) << name;
    EXPECT_LT(s.rms_m, 0.003) << name;
    EXPECT_GT(s.inliers, static_cast<int64_t>(m.cloud.size() / 4)) << name;
    // Generous: it runs once per session; the printed time is the one to read.
    EXPECT_LT(s.runtime_ms, 500) << name;
    // Deterministic.
    const SupportPlane again = Estimate(m);
    EXPECT_EQ(again.plane.normal, s.plane.normal);
    EXPECT_EQ(again.plane.offset, s.plane.offset);
  }
}

// The simulator's own tilted, raised table (sim::RandomizeSupport, as the benchmarks' world has
// it): rendered, fused and found.
TEST(SupportPlaneTest, FindsTheSimulatorsRandomizedTable) {
  const sim::Scenario original = sim::LoadBuiltinScenario("breakfast_table").value();
  int tested = 0;
  for (uint64_t seed = 0; seed < 20 && tested < 3; ++seed) {
    sim::SupportRandomization support;
    support.enabled = true;
    support.seed = seed;
    const sim::Scenario moved = sim::RandomizeSupport(original, support).value();
    const Plane& truth = moved.scene.table_plane();
    if (truth.TiltRad() < 1 * kDeg) continue;  // the tilted ones, which a level fit would miss
    ++tested;
    const ScannedScene scan = ScanScenario(moved);
    SupportPlaneRequest request;
    request.workspace_W = moved.scene.workspace_W();
    request.viewpoints_W = scan.viewpoints_W;
    const SupportPlane s = EstimateSupportPlane(scan.cloud, request);
    EXPECT_EQ(s.source, "ransac") << seed;
    EXPECT_LT(AngleDeg(s.plane.normal, truth.normal), 0.5) << seed;
    const Vector3d c = request.workspace_W.center();
    EXPECT_NEAR(s.plane.ZAt(c.x(), c.y()), truth.ZAt(c.x(), c.y()), 0.003) << seed;
    // The loose workspace's floor is centimetres off the table: the estimate did not take it.
    EXPECT_GT(std::abs(truth.ZAt(c.x(), c.y()) - request.workspace_W.min().z()), 0.009);
  }
  EXPECT_EQ(tested, 3);
}

TEST(SupportPlaneTest, FindsTheTableInACameraFrame) {
  // W is the first camera's frame: "up" is about -y and -z there, nowhere near +z.
  const ScannedScene& scan = Scan("sharp_tools");
  const absl::StatusOr<std::vector<CameraPose>> poses = PlanScan(ScanOptionsForWorkspace(
      scan.scenario.scene.workspace_W().min(), scan.scenario.scene.workspace_W().max()));
  ASSERT_TRUE(poses.ok() && !poses->empty());
  const Eigen::Isometry3d X_CW(poses->front().X_CW().matrix());
  const Moved m = Move(scan, X_CW);
  ASSERT_GT(AngleDeg(m.table.normal, Vector3d::UnitZ()), 60);
  const SupportPlane s = Estimate(m);
  EXPECT_FALSE(s.fallback) << s.source;
  EXPECT_LT(AngleDeg(s.plane.normal, m.table.normal), 0.5);
  const Vector3d c = m.workspace_W.center();
  EXPECT_NEAR(s.plane.Height(c), m.table.Height(c), 0.003);
}

// A grid of points on z = height over [x0, x1] x [y0, y1], skipping a box's footprint.
void AddGrid(double x0, double x1, double y0, double y1, double z, double step,
             const Eigen::AlignedBox2d& hole, PointCloud* cloud) {
  for (double x = x0; x <= x1 + 1e-9; x += step) {
    for (double y = y0; y <= y1 + 1e-9; y += step) {
      if (!hole.isEmpty() && hole.contains(Eigen::Vector2d(x, y))) continue;
      cloud->points.emplace_back(x, y, z);
    }
  }
}

TEST(SupportPlaneTest, ABoxTopLargerThanTheTableAroundItIsNotTheTable) {
  // A 40 x 40 cm box, 10 cm tall, on a 50 x 50 cm table: the top holds more points than the
  // table's visible rim, but the rim lies below it.
  PointCloud cloud;
  const Eigen::AlignedBox2d footprint(Eigen::Vector2d(0.05, 0.05), Eigen::Vector2d(0.45, 0.45));
  AddGrid(0, 0.5, 0, 0.5, 0.0, 0.004, footprint, &cloud);
  AddGrid(0.05, 0.45, 0.05, 0.45, 0.1, 0.004, {}, &cloud);
  SupportPlaneRequest request;
  request.workspace_W = Eigen::AlignedBox3d(Vector3d(-0.1, -0.1, -0.1), Vector3d(0.6, 0.6, 0.4));
  request.viewpoints_W = {Vector3d(0.25, 0.25, 0.8)};
  const SupportPlane s = EstimateSupportPlane(cloud, request);
  EXPECT_FALSE(s.fallback) << s.source;
  EXPECT_LT(AngleDeg(s.plane.normal, Vector3d::UnitZ()), 0.1);
  EXPECT_NEAR(s.plane.ZAt(0.25, 0.25), 0.0, 1e-3) << s.source;
}

TEST(SupportPlaneTest, NoPlaneFallsBackToTheWorkspaceFloor) {
  // Points strewn through a 40 cm cube: no 12 mm slab holds 5% of them.
  PointCloud cloud;
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-0.2f, 0.2f);
  for (int i = 0; i < 20000; ++i) {
    cloud.points.push_back(Eigen::Vector3f(0.5f, 0, 0.2f) +
                           Eigen::Vector3f(u(rng), u(rng), u(rng)));
  }
  SupportPlaneRequest request;
  request.workspace_W = Eigen::AlignedBox3d(Vector3d(0.2, -0.3, -0.02), Vector3d(0.8, 0.3, 0.4));
  const SupportPlane s = EstimateSupportPlane(cloud, request);
  EXPECT_TRUE(s.fallback);
  EXPECT_EQ(s.source.rfind("workspace-floor: warning: ", 0), 0u) << s.source;
  EXPECT_EQ(s.plane.normal, Vector3d::UnitZ());
  EXPECT_NEAR(s.plane.ZAt(0, 0), -0.02, 1e-12);
  EXPECT_EQ(s.inliers, 0);

  const SupportPlane empty = EstimateSupportPlane(PointCloud(), request);
  EXPECT_TRUE(empty.fallback);
  EXPECT_NEAR(empty.plane.ZAt(0, 0), -0.02, 1e-12);
}

// The least-squares plane of points, normal on the side of `towards`.
Plane FitPlane(const std::vector<Vector3d>& points, const Vector3d& towards) {
  Vector3d mean = Vector3d::Zero();
  for (const Vector3d& p : points) mean += p;
  mean /= points.size();
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Vector3d& p : points) scatter += (p - mean) * (p - mean).transpose();
  Vector3d n = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvectors().col(0);
  if (n.dot(towards) < 0) n = -n;
  return Plane::Through(mean, n);
}

TEST(SupportPlaneTest, ApcCaptureTableInItsCameraFrame) {
  P2A_REQUIRE_DATA(dir, "apc_tabletop_tsdf_fusion/sample");
  absl::StatusOr<Dataset> dataset = Dataset::Open(dir);
  ASSERT_TRUE(dataset.ok()) << dataset.status();
  // The workspace as a user would give it without knowing the table: the 2nd..98th percentile
  // box of the first view's points (W is its camera frame), padded by 5 cm.
  const PosedFrame first = *dataset->Load(0);
  std::vector<double> axis[3];
  for (int v = 0; v < first.depth.rows; v += 4) {
    for (int u = 0; u < first.depth.cols; u += 4) {
      const float d = first.depth.at<float>(v, u);
      if (!(d > 0 && d < 1.2f)) continue;
      const Vector3d p = first.pose.CameraToWorld(first.camera.Unproject({u, v}, d));
      for (int a = 0; a < 3; ++a) axis[a].push_back(p[a]);
    }
  }
  Eigen::AlignedBox3d workspace;
  for (int a = 0; a < 3; ++a) {
    std::sort(axis[a].begin(), axis[a].end());
    workspace.min()[a] = axis[a][axis[a].size() * 2 / 100] - 0.05;
    workspace.max()[a] = axis[a][axis[a].size() * 98 / 100] + 0.05;
  }
  RgbdFieldOptions field_options = RgbdFieldOptions::ForVoxel(0.004);
  field_options.max_depth_m = 1.2;
  absl::StatusOr<std::unique_ptr<RgbdField>> field = RgbdField::Create(workspace, 1, field_options);
  ASSERT_TRUE(field.ok()) << field.status();
  SupportPlaneRequest request;
  request.workspace_W = workspace;
  for (size_t i = 0; i < dataset->size(); ++i) {
    absl::StatusOr<PosedFrame> frame = dataset->Load(i);
    ASSERT_TRUE(frame.ok()) << frame.status();
    ASSERT_TRUE((*field)->AddFrame(*frame).ok());
    request.viewpoints_W.push_back(frame->pose.position_W());
  }
  absl::StatusOr<PointCloud> cloud = (*field)->ExtractCloud();
  ASSERT_TRUE(cloud.ok()) << cloud.status();
  const SupportPlane s = EstimateSupportPlane(*cloud, request);
  std::printf(
      "APC: %zu points: normal (%.4f, %.4f, %.4f), offset %.4f, %lld inliers, rms %.2f mm, "
      "%.1f ms, %s\n",
      cloud->size(), s.plane.normal.x(), s.plane.normal.y(), s.plane.normal.z(), s.plane.offset,
      static_cast<long long>(s.inliers), s.rms_m * 1e3, s.runtime_ms, s.source.c_str());
  ASSERT_FALSE(s.fallback) << s.source;
  // The table's points: a generous 1.5 cm band about the estimate, fitted by least squares.
  std::vector<Vector3d> band;
  int64_t above = 0, below = 0;
  for (const Eigen::Vector3f& p : cloud->points) {
    const double h = s.plane.Height(p);
    if (std::abs(h) < 0.015) band.push_back(p.cast<double>());
    above += h > 0.015;
    below += h < -0.015;
  }
  ASSERT_GT(band.size(), cloud->size() / 5);
  const Plane fit = FitPlane(band, s.plane.normal);
  EXPECT_LT(AngleDeg(fit.normal, s.plane.normal), 5);
  // Every camera looks down at it, and the bin and its objects stand on it.
  for (const Vector3d& v : request.viewpoints_W) EXPECT_GT(s.plane.Height(v), 0.1);
  EXPECT_GT(above, 10 * below);
}

// Grasps on a scene raised by 4 cm: with the estimated table every hand stays above the real
// one; with the plane left at the (loose) workspace's floor, the table is an object to grasp.
TEST(SupportPlaneTest, GraspsKeepAboveTheEstimatedTable) {
  const ScannedScene& scan = Scan("desk_markers");
  const Moved m = Move(scan, Eigen::Isometry3d(Eigen::Translation3d(0, 0, 0.04)));
  const SupportPlane s = Estimate(m);
  ASSERT_FALSE(s.fallback) << s.source;
  GraspOptions options;
  options.max_grasps = 0;
  GraspRequest request;
  request.viewpoints_W = m.viewpoints_W;
  request.workspace_W = m.workspace_W;
  request.support = s.plane;
  absl::StatusOr<GraspResult> on_table = GenerateGrasps(m.cloud, request, options);
  ASSERT_TRUE(on_table.ok()) << on_table.status();
  ASSERT_GE(on_table->grasps.size(), 10u) << on_table->empty_reason;
  for (const Grasp& g : on_table->grasps) {
    EXPECT_TRUE(testing::IsCollisionFree(g, m.cloud, options, m.table, options.voxel_size_m / 2));
  }
  request.support = Plane::Horizontal(m.workspace_W.min().z());
  absl::StatusOr<GraspResult> on_floor = GenerateGrasps(m.cloud, request, options);
  ASSERT_TRUE(on_floor.ok()) << on_floor.status();
  // The table's points join the objects' (a few times as many): another search, other grasps.
  EXPECT_GT(on_floor->stats.cloud_points, 2 * on_table->stats.cloud_points);
  ASSERT_FALSE(on_floor->grasps.empty());
  EXPECT_FALSE(on_floor->grasps.size() == on_table->grasps.size() &&
               on_floor->grasps.front().X_WG.IsApprox(on_table->grasps.front().X_WG, 1e-6));
  // Measured from the real table, the pinches of parts lying flat reach down close to it.
  double lowest = INFINITY;
  for (const Grasp& g : on_table->grasps) {
    for (const testing::HandBox& box : testing::HandBoxes(g, options)) {
      for (int corner = 0; corner < 8; ++corner) {
        const Vector3d c(corner & 1 ? 1 : -1, corner & 2 ? 1 : -1, corner & 4 ? 1 : -1);
        lowest =
            std::min(lowest, m.table.Height(g.X_WG * (box.center_G + c.cwiseProduct(box.half))));
      }
    }
  }
  EXPECT_LT(lowest, 0.004);
  // Only the nearest ones: the hands' clearance is from the estimate, within its error.
  EXPECT_GT(lowest, 0.0);
  std::printf("lowest hand corner %.2f mm above the table; %zu and %zu grasps\n", lowest * 1e3,
              on_table->grasps.size(), on_floor->grasps.size());
}

TEST(SupportPlaneTest, PlaceSpotsLieOnTheTiltedTable) {
  // A tilted, raised table (2 degrees, 4 cm up) with a relevant patch in its middle.
  const Eigen::Isometry3d X = Eigen::Translation3d(0.55, 0, 0.04) *
                              Eigen::AngleAxisd(2 * kDeg, Vector3d(0.3, 1, 0).normalized()) *
                              Eigen::Translation3d(-0.55, 0, 0);
  PointCloud cloud;
  AddGrid(0.3, 0.8, -0.25, 0.25, 0, 0.003, {}, &cloud);
  std::vector<float>& relevancy = cloud.channels["relevancy_0"];
  for (Eigen::Vector3f& p : cloud.points) {
    relevancy.push_back((p.head<2>() - Eigen::Vector2f(0.55f, 0)).norm() < 0.06f ? 1.f : 0.f);
    p = (X * p.cast<double>()).cast<float>();
  }
  const Plane truth = Plane::Through(X.translation(), X.linear() * Vector3d::UnitZ());
  SupportPlaneRequest support_request;
  support_request.workspace_W =
      Eigen::AlignedBox3d(Vector3d(0.25, -0.3, -0.05), Vector3d(0.85, 0.3, 0.35));
  support_request.viewpoints_W = {Vector3d(0.5, 0, 0.7)};
  const SupportPlane s = EstimateSupportPlane(cloud, support_request);
  ASSERT_FALSE(s.fallback) << s.source;
  EXPECT_LT(AngleDeg(s.plane.normal, truth.normal), 0.1);

  PlaceRequest request;
  request.relevancy_channel = "relevancy_0";
  request.workspace_W = support_request.workspace_W;
  request.support = s.plane;
  PlaceOptions options;
  options.footprint_radius_m = 0.02;
  absl::StatusOr<PlaceResult> result = FindPlacePoses(cloud, request, options);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->poses.empty()) << result->empty_reason;
  for (const PlacePose& pose : result->poses) {
    EXPECT_NEAR(truth.Height(pose.spot_W), 0, 0.001);
    EXPECT_LT(AngleDeg(pose.normal_W, truth.normal), 0.5);
    EXPECT_LT(pose.tilt_rad, 0.5 * kDeg);  // from the table's normal, not W's +z
    // Released straight down the table's normal, the object's bottom just above it.
    EXPECT_LT(AngleDeg(-pose.X_WG.rotation().col(0), truth.normal), 0.5);
    EXPECT_GT(truth.Height(pose.X_WG.translation()), options.grasp_height_m);
  }
}

}  // namespace
}  // namespace p2a::grasp
