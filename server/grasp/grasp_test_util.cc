#include "server/grasp/grasp_test_util.h"

#include <map>
#include <memory>

#include "absl/strings/str_format.h"
#include "common/geometry/scan_planner.h"
#include "server/field/tsdf/rgbd_field.h"
#include "sim/renderer.h"

namespace p2a::grasp::testing {

const ScannedScene& Scan(const std::string& name) {
  static std::map<std::string, std::unique_ptr<ScannedScene>> scans;
  std::unique_ptr<ScannedScene>& scan = scans[name];
  if (scan) return *scan;
  absl::StatusOr<sim::Scenario> scenario = sim::LoadBuiltinScenario(name);
  EXPECT_TRUE(scenario.ok()) << scenario.status();
  scan = std::make_unique<ScannedScene>(ScanScenario(*scenario));
  return *scan;
}

ScannedScene ScanScenario(const sim::Scenario& scenario) {
  const sim::SceneModel& scene = scenario.scene;
  const absl::StatusOr<PinholeCamera> camera = D435iColorCamera();
  const absl::StatusOr<std::vector<CameraPose>> poses =
      PlanScan(ScanOptionsForWorkspace(scene.workspace_W().min(), scene.workspace_W().max()));
  absl::StatusOr<std::unique_ptr<RgbdField>> field = RgbdField::Create(scene.workspace_W(), 1);
  EXPECT_TRUE(camera.ok() && poses.ok() && field.ok());
  ScannedScene scan{scenario, {}, {}};
  for (size_t i = 0; i < poses->size(); ++i) {
    sim::RenderOptions options;
    options.depth_noise.enabled = true;
    options.depth_noise.seed = i;
    absl::StatusOr<sim::RenderedView> view = sim::Render(scene, *camera, (*poses)[i], options);
    EXPECT_TRUE(view.ok()) << view.status();
    PosedFrame frame{"view", view->color, view->depth, *camera, (*poses)[i]};
    EXPECT_TRUE((*field)->AddFrame(frame).ok());
    scan.viewpoints_W.push_back((*poses)[i].position_W());
  }
  absl::StatusOr<PointCloud> cloud = (*field)->ExtractCloud();
  EXPECT_TRUE(cloud.ok()) << cloud.status();
  scan.cloud = std::move(*cloud);
  return scan;
}

std::vector<HandBox> HandBoxes(const Grasp& grasp, const GraspOptions& options) {
  const GripperModel& g = options.gripper;
  const double d = grasp.depth_m, L = g.finger_length_m, t = g.finger_thickness_m;
  const double y = g.max_opening_m / 2 + t / 2;
  const double back = g.palm_depth_m + options.pregrasp_distance_m;
  return {{{d - L / 2, -y, 0}, {L / 2, t / 2, g.finger_height_m / 2}},
          {{d - L / 2, y, 0}, {L / 2, t / 2, g.finger_height_m / 2}},
          {{d - L - back / 2, 0, 0}, {back / 2, g.palm_width_m / 2, g.palm_height_m / 2}}};
}

::testing::AssertionResult IsCollisionFree(const Grasp& grasp, const PointCloud& cloud_W,
                                           const GraspOptions& options, const Plane& support,
                                           double tolerance_m) {
  if (!(grasp.width_m > 0 && grasp.width_m <= options.gripper.max_opening_m)) {
    return ::testing::AssertionFailure() << "width " << grasp.width_m << " outside the opening";
  }
  const RigidTransform X_GW = grasp.X_WG.inverse();
  const std::vector<HandBox> boxes = HandBoxes(grasp, options);
  for (const HandBox& box : boxes) {
    // The lowest corner of the box in the world.
    double lowest = INFINITY;
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d s(corner & 1 ? 1 : -1, corner & 2 ? 1 : -1, corner & 4 ? 1 : -1);
      lowest =
          std::min(lowest, support.Height(grasp.X_WG * (box.center_G + s.cwiseProduct(box.half))));
    }
    if (lowest < 0) {
      return ::testing::AssertionFailure()
             << absl::StrFormat("hand reaches %.4f m below the table", -lowest);
    }
  }
  for (const Eigen::Vector3f& p : cloud_W.points) {
    if (support.Height(p) <= options.table_band_m) continue;
    const Eigen::Vector3d p_G = X_GW * p.cast<double>();
    for (size_t b = 0; b < boxes.size(); ++b) {
      if (((p_G - boxes[b].center_G).cwiseAbs() - boxes[b].half).maxCoeff() < -tolerance_m) {
        return ::testing::AssertionFailure()
               << absl::StrFormat("cloud point (%.4f, %.4f, %.4f) inside %s", p.x(), p.y(), p.z(),
                                  b < 2 ? "a finger" : "the palm or its approach corridor");
      }
    }
  }
  return ::testing::AssertionSuccess();
}

namespace {

// The smallest angle between `direction` and the normals of the cone (pairs joined by arcs).
double AngleToCone(const std::vector<Eigen::Vector3d>& normals, const Eigen::Vector3d& direction) {
  double best = M_PI;
  for (size_t i = 0; i < normals.size(); ++i) {
    for (size_t j = i; j < normals.size(); ++j) {
      for (double t = 0; t <= 1.0; t += 0.02) {
        const Eigen::Vector3d n = ((1 - t) * normals[i] + t * normals[j]).normalized();
        best = std::min(best, std::acos(std::clamp(n.dot(direction), -1.0, 1.0)));
      }
    }
  }
  return best;
}

}  // namespace

::testing::AssertionResult IsAntipodal(const Grasp& grasp, const NormalCone& normals,
                                       const GraspOptions& options) {
  const Eigen::Vector3d& a = grasp.contacts_W[0];
  const Eigen::Vector3d& b = grasp.contacts_W[1];
  const Eigen::Vector3d d = (b - a).normalized();
  // Finger a pushes along +d, so a's outward normal must be near -d; b's near +d.
  const double angle_a = AngleToCone(normals(a), -d), angle_b = AngleToCone(normals(b), d);
  const double limit = std::atan(options.friction_coefficients.back());
  if (angle_a <= limit && angle_b <= limit) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << absl::StrFormat(
             "contacts (%.4f %.4f %.4f) and (%.4f %.4f %.4f) outside the friction cone: "
             "angles %.1f and %.1f deg",
             a.x(), a.y(), a.z(), b.x(), b.y(), b.z(), angle_a * 180 / M_PI, angle_b * 180 / M_PI);
}

}  // namespace p2a::grasp::testing
