#include "sim/world.h"

#include <gtest/gtest.h>

#include <cmath>

#include "point2act/v1/scene.pb.h"
#include "sim/ground_truth.h"

namespace p2a::sim {
namespace {

SupportRandomization Randomized(uint64_t seed) {
  SupportRandomization options;
  options.enabled = true;
  options.seed = seed;
  return options;
}

TEST(SupportRandomizationTest, MovesEveryBuiltinSceneAsOneRigidBodyWithinTheLimits) {
  int raised = 0, lowered = 0, total = 0;
  double max_tilt_deg = 0;
  for (const std::string& name : BuiltinScenarioNames()) {
    const Scenario original = LoadBuiltinScenario(name).value();
    for (uint64_t seed = 0; seed < 4; ++seed) {
      absl::StatusOr<Scenario> moved = RandomizeSupport(original, Randomized(seed));
      ASSERT_TRUE(moved.ok()) << name << " seed " << seed << ": " << moved.status();
      const Plane& plane = moved->scene.table_plane();
      const Eigen::Vector3d top =
          original.scene.table_plane().Project(original.scene.workspace_W().center());
      const double height = plane.Height(top);  // the file's top point against the new plane
      EXPECT_LE(std::abs(height), 0.05 + 1e-9) << name;
      const double tilt_deg = plane.TiltRad() * 180 / M_PI;
      EXPECT_LE(tilt_deg, 2.0 + 1e-9) << name;
      max_tilt_deg = std::max(max_tilt_deg, tilt_deg);
      (height < 0 ? raised : lowered) += 1;
      ++total;
      // Every part keeps its height above the table: the scene moved with it.
      for (int label = 2; label < original.scene.num_labels(); ++label) {
        const Eigen::Vector3d before = SamplePartSurface(original.scene, label, 1, 7).front();
        const Eigen::Vector3d after = SamplePartSurface(moved->scene, label, 1, 7).front();
        EXPECT_NEAR(original.scene.table_plane().Height(before), plane.Height(after), 1e-6)
            << name << " " << original.scene.LabelName(label);
      }
      // A loose box: its floor is no longer the table.
      EXPECT_LT(moved->scene.workspace_W().min().z(), plane.ZAt(top.x(), top.y()) - 0.009);
    }
  }
  EXPECT_GT(raised, total / 5);
  EXPECT_GT(lowered, total / 5);
  EXPECT_GT(max_tilt_deg, 1.0);
}

TEST(SupportRandomizationTest, IsDeterministicPerSceneAndSeedAndOffKeepsTheScene) {
  const Scenario original = LoadBuiltinScenario("office_supplies").value();
  const Scenario a = RandomizeSupport(original, Randomized(3)).value();
  const Scenario b = RandomizeSupport(original, Randomized(3)).value();
  const Scenario c = RandomizeSupport(original, Randomized(4)).value();
  EXPECT_EQ(a.scene.table_plane().normal, b.scene.table_plane().normal);
  EXPECT_EQ(a.scene.table_plane().offset, b.scene.table_plane().offset);
  EXPECT_NE(a.scene.table_plane().offset, c.scene.table_plane().offset);
  const Scenario same = RandomizeSupport(original, SupportRandomization{}).value();
  EXPECT_EQ(same.scene.table_plane().offset, 0);
  EXPECT_EQ(same.scene.workspace_W().min(), original.scene.workspace_W().min());
}

TEST(SupportRandomizationTest, RejectsLimitsOutOfRange) {
  const Scenario original = LoadBuiltinScenario("office_supplies").value();
  SupportRandomization options = Randomized(0);
  options.max_tilt_deg = 45;
  absl::StatusOr<Scenario> moved = RandomizeSupport(original, options);
  ASSERT_FALSE(moved.ok());
  EXPECT_NE(moved.status().message().find("max tilt"), std::string::npos) << moved.status();
  EXPECT_NE(moved.status().message().find("45"), std::string::npos) << moved.status();
}

TEST(SceneModelTest, TableNormalMustPointUp) {
  point2act::v1::Scene scene = LoadBuiltinScenario("office_supplies").value().scene.proto();
  scene.mutable_table()->mutable_normal()->set_x(1);
  scene.mutable_table()->mutable_normal()->set_z(0.2);
  absl::StatusOr<SceneModel> model = SceneModel::Create(scene);
  ASSERT_FALSE(model.ok());
  EXPECT_NE(model.status().message().find("scene.table.normal"), std::string::npos)
      << model.status();
}

}  // namespace
}  // namespace p2a::sim
