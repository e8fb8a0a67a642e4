// Grasps on rendered sim scenes fused by the RGB-D field, with relevancy from the ground truth
// (distance to a part): every grasp is collision-free and antipodal by the scene's true normals;
// relevancy on a mug's handle picks a grasp that closes on the handle, on a knife's handle one
// that never closes on the blade, on a marker's cap one on the marker, on a spoon lying flat one
// that pinches its handle.
#include <gtest/gtest.h>

#include <map>
#include <memory>
#include <optional>

#include "absl/strings/str_format.h"
#include "common/geometry/grasp_execution.h"
#include "common/geometry/scan_planner.h"
#include "server/field/tsdf/rgbd_field.h"
#include "server/grasp/grasp_generator.h"
#include "server/grasp/grasp_test_util.h"
#include "sim/ground_truth.h"
#include "sim/renderer.h"
#include "sim/scenario.h"

namespace p2a::grasp {
namespace {

using Eigen::Vector3d;
using testing::Scan;
using testing::ScannedScene;

// Relevancy from the ground truth: 1 on the part, falling off over about a centimetre, as a
// fused MLLM field spreads a little beyond the part.
void SetRelevancy(const ScannedScene& scan, const std::string& part, PointCloud* cloud) {
  const absl::StatusOr<int> label = scan.scenario.scene.LabelOf(part);
  ASSERT_TRUE(label.ok()) << label.status();
  std::vector<float>& r = cloud->channels["relevancy_0"];
  for (size_t i = 0; i < cloud->size(); ++i) {
    const double d =
        sim::DistanceToPart(scan.scenario.scene, *label, cloud->points[i].cast<double>());
    r[i] = static_cast<float>(std::exp(-(d / 0.01) * (d / 0.01)));
  }
}

// The scene's signed distance at q: the union of its primitives.
double SceneDistance(const sim::SceneModel& scene, const Vector3d& q) {
  double d = INFINITY;
  for (const sim::PlacedPrimitive& prim : scene.primitives()) {
    d = std::min(d, sim::SignedDistance(prim.shape, prim.X_PW * q));
  }
  return d;
}

// Where a pad closing along `dir` through `contact` first meets the scene: from 2 cm outside the
// contact, in 0.25 mm steps.
Vector3d FirstTouchAlong(const sim::SceneModel& scene, const Vector3d& contact,
                         const Vector3d& dir) {
  Vector3d q = contact - 0.02 * dir;
  for (int i = 0; i < 160 && SceneDistance(scene, q) > 0; ++i) q += 0.00025 * dir;
  return q;
}

// The scene's outward normals near p: the gradient of the union's signed distance just outside
// p in each axis direction, so that at an edge the faces on both sides are found.
std::vector<Vector3d> SceneNormals(const sim::SceneModel& scene, const Vector3d& p) {
  auto sdf = [&](const Vector3d& q) { return SceneDistance(scene, q); };
  auto gradient = [&](const Vector3d& q) {
    Vector3d g;
    for (int a = 0; a < 3; ++a) {
      const Vector3d e = 2e-4 * Vector3d::Unit(a);
      g[a] = sdf(q + e) - sdf(q - e);
    }
    return g.normalized();
  };
  std::vector<Vector3d> normals = {gradient(p)};
  for (int a = 0; a < 6; ++a) {
    const Vector3d q = p + (a < 3 ? 1.5e-3 : -1.5e-3) * Vector3d::Unit(a % 3);
    if (sdf(q) > 0) normals.push_back(gradient(q));
  }
  return normals;
}

GraspRequest RequestFor(const ScannedScene& scan, const std::string& channel) {
  GraspRequest request;
  request.relevancy_channel = channel;
  request.viewpoints_W = scan.viewpoints_W;
  request.workspace_W = scan.scenario.scene.workspace_W();
  return request;
}

// The generator's first-ranked grasp on `cloud` by its relevancy_0, for options.seed = seed;
// none (a test failure) where it found none.
std::optional<Grasp> FirstRanked(const ScannedScene& scan, const PointCloud& cloud, uint64_t seed) {
  GraspOptions options;
  options.seed = seed;
  absl::StatusOr<GraspResult> result =
      GenerateGrasps(cloud, RequestFor(scan, "relevancy_0"), options);
  if (!result.ok() || result->grasps.empty()) {
    ADD_FAILURE() << "seed " << seed << ": "
                  << (result.ok() ? result->empty_reason : result.status().ToString());
    return std::nullopt;
  }
  return result->grasps.front();
}

double DistanceTo(const ScannedScene& scan, const std::string& part, const Vector3d& p) {
  return sim::DistanceToPart(scan.scenario.scene, *scan.scenario.scene.LabelOf(part), p);
}

TEST(GraspSceneTest, EveryGraspIsCollisionFreeAndAntipodal) {
  for (const std::string name : {"sharp_tools", "desk_markers"}) {
    const ScannedScene& scan = Scan(name);
    GraspOptions options;
    options.max_grasps = 0;
    absl::StatusOr<GraspResult> result = GenerateGrasps(scan.cloud, RequestFor(scan, ""), options);
    ASSERT_TRUE(result.ok()) << result.status();
    ASSERT_GE(result->grasps.size(), 10u) << name << ": " << result->empty_reason;
    for (const Grasp& g : result->grasps) {
      EXPECT_TRUE(
          testing::IsCollisionFree(g, scan.cloud, options, Plane(), options.voxel_size_m / 2))
          << name;
      // A contact in the table band (a pinch from above on a part lying flat) is where the cloud
      // sees nothing: there the pad's true contact is where its closing line meets the scene.
      Grasp truth = g;
      const Vector3d closing = (g.contacts_W[1] - g.contacts_W[0]).normalized();
      for (int side = 0; side < 2; ++side) {
        if (g.contacts_W[side].z() > options.table_band_m + 0.002) continue;
        truth.contacts_W[side] = FirstTouchAlong(scan.scenario.scene, g.contacts_W[side],
                                                 side == 0 ? closing : Vector3d(-closing));
      }
      EXPECT_TRUE(testing::IsAntipodal(
          truth, [&](const Vector3d& p) { return SceneNormals(scan.scenario.scene, p); }, options))
          << name << ", approach " << g.X_WG.rotation().col(0).transpose();
    }
  }
}

TEST(GraspSceneTest, RelevancyOnTheMugHandleClosesOnTheHandle) {
  const ScannedScene& scan = Scan("sharp_tools");
  PointCloud cloud = scan.cloud;
  SetRelevancy(scan, "white_mug/handle", &cloud);
  absl::StatusOr<GraspResult> result = GenerateGrasps(cloud, RequestFor(scan, "relevancy_0"), {});
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->grasps.empty()) << result->empty_reason;
  const Grasp& chosen = result->grasps.front();
  for (const Vector3d& contact : chosen.contacts_W) {
    EXPECT_LT(DistanceTo(scan, "white_mug/handle", contact), 0.004);
    EXPECT_GT(DistanceTo(scan, "white_mug/body", contact), 0.004);
  }
}

TEST(GraspSceneTest, RelevancyOnTheKnifeHandleNeverClosesOnTheBlade) {
  const ScannedScene& scan = Scan("sharp_tools");
  PointCloud cloud = scan.cloud;
  SetRelevancy(scan, "knife/handle", &cloud);
  for (uint64_t seed = 0; seed < 4; ++seed) {
    const std::optional<Grasp> found = FirstRanked(scan, cloud, seed);
    ASSERT_TRUE(found.has_value());
    const Grasp& chosen = *found;
    for (const Vector3d& contact : chosen.contacts_W) {
      EXPECT_LT(DistanceTo(scan, "knife/handle", contact), 0.004) << "seed " << seed;
      EXPECT_GT(DistanceTo(scan, "knife/blade", contact), 0.004) << "seed " << seed;
    }
  }
}

TEST(GraspSceneTest, RelevancyOnAMarkerCapGraspsThatMarker) {
  const ScannedScene& scan = Scan("desk_markers");
  PointCloud cloud = scan.cloud;
  SetRelevancy(scan, "red_marker/cap", &cloud);
  absl::StatusOr<GraspResult> result = GenerateGrasps(cloud, RequestFor(scan, "relevancy_0"), {});
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->grasps.empty()) << result->empty_reason;
  const Grasp& chosen = result->grasps.front();
  for (const Vector3d& contact : chosen.contacts_W) {
    EXPECT_LT(DistanceTo(scan, "red_marker/cap", contact), 0.004);
  }
  // A marker is thin: the hand closes to about its diameter.
  EXPECT_LT(chosen.width_m, 0.03);
}

// A spoon lies flat: its 9 mm handle is a bump in the fused cloud whose normals point up, and
// only a pinch from above at its outline, fingertips 1.5 mm above the table, closes on it.
TEST(GraspSceneTest, RelevancyOnAFlatSpoonHandlePinchesTheHandle) {
  const ScannedScene& scan = Scan("breakfast_table");
  PointCloud cloud = scan.cloud;
  SetRelevancy(scan, "spoon/handle", &cloud);
  absl::StatusOr<GraspResult> result = GenerateGrasps(cloud, RequestFor(scan, "relevancy_0"), {});
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->grasps.empty()) << result->empty_reason;
  const Grasp& chosen = result->grasps.front();
  EXPECT_GT(chosen.relevancy, 0.5);
  for (const Vector3d& contact : chosen.contacts_W) {
    EXPECT_LT(DistanceTo(scan, "spoon/handle", contact), 0.004);
  }
  EXPECT_LT(chosen.width_m, 0.015);                     // across the 9 mm handle
  EXPECT_LT(chosen.X_WG.rotation().col(0).z(), -0.99);  // straight down
}

// The spoon's bowl is a 7 mm disc whose lower 4 mm hide in the table band: the fused cloud is a
// sheet that would tilt between the pads, and only the disc going on down to the table makes
// a pinch from above across it stable.
TEST(GraspSceneTest, AFlatSpoonBowlGetsAPinchAcrossIt) {
  const ScannedScene& scan = Scan("breakfast_table");
  PointCloud cloud = scan.cloud;
  SetRelevancy(scan, "spoon/bowl", &cloud);
  GraspOptions options;
  options.max_grasps = 0;
  absl::StatusOr<GraspResult> result =
      GenerateGrasps(cloud, RequestFor(scan, "relevancy_0"), options);
  ASSERT_TRUE(result.ok()) << result.status();
  int across = 0;
  for (const Grasp& g : result->grasps) {
    const bool on_bowl = DistanceTo(scan, "spoon/bowl", g.contacts_W[0]) < 0.004 &&
                         DistanceTo(scan, "spoon/bowl", g.contacts_W[1]) < 0.004;
    if (!on_bowl) continue;
    ++across;
    EXPECT_NEAR(g.width_m, 0.036, 0.004);            // the bowl's diameter
    EXPECT_LT(g.X_WG.rotation().col(0).z(), -0.99);  // straight down
  }
  EXPECT_GT(across, 0);
}

// A scene of the given objects (JSON) on desk_markers' table and workspace.
sim::Scenario SceneOf(const std::string& name, const std::string& objects_json) {
  const std::string json = R"({"scene": {"name": ")" + name + R"(",
    "workspace": {"min": {"x": 0.3, "y": -0.25, "z": 0}, "max": {"x": 0.8, "y": 0.25, "z": 0.3}},
    "table": {"top_center": {"x": 0.55, "y": 0, "z": 0}, "size": {"x": 1.0, "y": 0.9, "z": 0.04},
              "color": {"r": 0.76, "g": 0.58, "b": 0.36}, "friction": 0.5},
    "objects": [)" + objects_json +
                           R"(]}})";
  absl::StatusOr<sim::Scenario> scenario = sim::ParseScenarioJson(json, name);
  EXPECT_TRUE(scenario.ok()) << scenario.status();
  return *std::move(scenario);
}

// An upright cylinder part: radius, bottom and top heights, colour.
std::string Cylinder(const std::string& name, double r, double z0, double z1, double red) {
  return absl::StrFormat(
      R"({"name": "%s", "primitives": [{"pose": {"translation": {"x": 0, "y": 0, "z": %g}},
          "cylinder": {"radius": %g, "length": %g}}], "color": {"r": %g, "g": 0.3, "b": 0.3},
          "mass": 0.05, "friction": 0.6})",
      name, (z0 + z1) / 2, r, z1 - z0, red);
}

// A pen lying along x at (x, y) on the table.
std::string LyingPen(const std::string& name, double x, double y, double red) {
  return absl::StrFormat(
      R"({"name": "%s", "category": "pen", "pose": {"translation": {"x": %g, "y": %g, "z": 0}},
          "parts": [{"name": "body", "primitives": [{"pose": {"translation": {"x": 0, "y": 0,
          "z": 0.005}, "rpy": {"x": 0, "y": 1.570796, "z": 0}}, "cylinder": {"radius": 0.005,
          "length": 0.14}}], "color": {"r": %g, "g": 0.2, "b": 0.6}, "mass": 0.01,
          "friction": 0.6}]})",
      name, x, y, red);
}

// The part of `scan` nearest to p ("object/part").
std::string NearestPart(const ScannedScene& scan, const Vector3d& p) {
  const sim::SceneModel& scene = scan.scenario.scene;
  std::string nearest;
  double best = INFINITY;
  for (int label = 2; label < scene.num_labels(); ++label) {
    const double d = sim::DistanceToPart(scene, label, p);
    if (d < best) {
      best = d;
      nearest = scene.PartOfLabel(label).full_name;
    }
  }
  return nearest;
}

// A small cap on a large bottle: the grasp holds the cap, not the bottle under it, though the
// relevancy spreads a centimetre onto the neck and a grasp across the shoulder lies near the cap.
TEST(GraspSceneTest, RelevancyOnABottleCapGraspsTheCap) {
  const ScannedScene scan = testing::ScanScenario(SceneOf(
      "bottle_cap",
      R"({"name": "bottle", "category": "bottle", "pose": {"translation": {"x": 0.55, "y": 0,
          "z": 0}}, "parts": [)" +
          Cylinder("body", 0.032, 0, 0.15, 0.2) + "," + Cylinder("neck", 0.013, 0.15, 0.175, 0.2) +
          "," + Cylinder("cap", 0.016, 0.175, 0.195, 0.9) + "]}"));
  PointCloud cloud = scan.cloud;
  SetRelevancy(scan, "bottle/cap", &cloud);
  for (uint64_t seed = 0; seed < 3; ++seed) {
    const std::optional<Grasp> found = FirstRanked(scan, cloud, seed);
    ASSERT_TRUE(found.has_value());
    const Grasp& chosen = *found;
    for (const Vector3d& contact : chosen.contacts_W) {
      EXPECT_EQ(NearestPart(scan, contact), "bottle/cap") << "seed " << seed;
      EXPECT_LT(DistanceTo(scan, "bottle/cap", contact), 0.004) << "seed " << seed;
    }
  }
}

// Two pens 2 cm apart, room for a finger between them: the grasp pinches the named one alone,
// not both in one wide pinch.
TEST(GraspSceneTest, TwoPensSideBySideGraspTheNamedOneAlone) {
  const ScannedScene scan =
      testing::ScanScenario(SceneOf("two_pens", LyingPen("blue_pen", 0.55, -0.015, 0.1) + "," +
                                                    LyingPen("red_pen", 0.55, 0.015, 0.9)));
  for (const std::string named : {"blue_pen", "red_pen"}) {
    const std::string other = named == "blue_pen" ? "red_pen/body" : "blue_pen/body";
    PointCloud cloud = scan.cloud;
    SetRelevancy(scan, named + "/body", &cloud);
    for (uint64_t seed = 0; seed < 3; ++seed) {
      const std::optional<Grasp> found = FirstRanked(scan, cloud, seed);
      ASSERT_TRUE(found.has_value());
      const Grasp& chosen = *found;
      for (const Vector3d& contact : chosen.contacts_W) {
        EXPECT_LT(DistanceTo(scan, named + "/body", contact), 0.004) << named << ", seed " << seed;
        EXPECT_GT(DistanceTo(scan, other, contact), 0.004) << named << ", seed " << seed;
      }
      EXPECT_LT(chosen.width_m, 0.014) << named << ", seed " << seed;  // one 10 mm pen
    }
  }
}

// The hand where the agent and the lift check put it: at the pre-grasp, kPreGraspDistanceM back
// along the approach, opened as PreGraspOpening says (as wide as the grasp's path was checked
// with), and at every centimetre on the
// way in. Every grasp the generator returns in cluttered scenes keeps that whole path clear of
// the cloud, and its pre-grasp pose is the one the agent receives.
TEST(GraspSceneTest, NoGraspIsReturnedWhosePreGraspOrApproachCollides) {
  for (const std::string name : {"packing_box", "desk_markers", "sharp_tools"}) {
    const ScannedScene& scan = Scan(name);
    GraspOptions options;
    options.max_grasps = 0;
    absl::StatusOr<GraspResult> result = GenerateGrasps(scan.cloud, RequestFor(scan, ""), options);
    ASSERT_TRUE(result.ok()) << result.status();
    ASSERT_GE(result->grasps.size(), 10u) << name << ": " << result->empty_reason;
    const GripperModel& hand = options.gripper;
    for (const Grasp& g : result->grasps) {
      const Vector3d approach_W = g.X_WG.rotation().col(0);
      EXPECT_NEAR((g.robot.X_WT.translation() - g.robot.X_WT_pregrasp.translation()).norm(),
                  kPreGraspDistanceM, 1e-6);
      EXPECT_NEAR((g.robot.X_WT.translation() - g.robot.X_WT_pregrasp.translation())
                      .normalized()
                      .dot(approach_W),
                  1.0, 1e-6);
      const double opening = PreGraspOpening(g.width_m, g.opening_m, hand.max_opening_m);
      EXPECT_GE(opening, std::min(g.width_m + kOpenMarginM, hand.max_opening_m) - 1e-9);
      const double L = hand.finger_length_m, t = hand.finger_thickness_m;
      const double y = opening / 2 + t / 2;
      const double tol = options.voxel_size_m / 2;
      for (double back = kPreGraspDistanceM; back > -1e-9; back -= 0.01) {
        const double tip = g.depth_m - back;
        const std::vector<testing::HandBox> boxes = {
            {{tip - L / 2, -y, 0}, {L / 2, t / 2, hand.finger_height_m / 2}},
            {{tip - L / 2, y, 0}, {L / 2, t / 2, hand.finger_height_m / 2}},
            {{tip - L - hand.palm_depth_m / 2, 0, 0},
             {hand.palm_depth_m / 2, hand.palm_width_m / 2, hand.palm_height_m / 2}}};
        const RigidTransform X_GW = g.X_WG.inverse();
        for (const Eigen::Vector3f& p : scan.cloud.points) {
          if (p.z() <= options.table_band_m) continue;
          const Vector3d p_G = X_GW * p.cast<double>();
          for (const testing::HandBox& box : boxes) {
            ASSERT_GE(((p_G - box.center_G).cwiseAbs() - box.half).maxCoeff(), -tol)
                << name << ": point " << p.transpose() << " in the hand " << back
                << " m back from the grasp, approach " << approach_W.transpose();
          }
        }
      }
    }
  }
}

TEST(GraspSceneTest, SameSeedSameGrasps) {
  const ScannedScene& scan = Scan("sharp_tools");
  absl::StatusOr<GraspResult> a = GenerateGrasps(scan.cloud, RequestFor(scan, ""), {});
  absl::StatusOr<GraspResult> b = GenerateGrasps(scan.cloud, RequestFor(scan, ""), {});
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->grasps.size(), b->grasps.size());
  for (size_t i = 0; i < a->grasps.size(); ++i) {
    EXPECT_EQ(ToGraspnetArray(a->grasps[i]), ToGraspnetArray(b->grasps[i]));
  }
}

}  // namespace
}  // namespace p2a::grasp
