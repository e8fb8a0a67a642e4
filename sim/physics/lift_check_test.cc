#include "sim/physics/lift_check.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "point2act/v1/scene.pb.h"
#include "sim/scenario.h"
#include "sim/test_scenes.h"

namespace p2a::sim {
namespace {

using Eigen::Vector3d;
using ::testing::HasSubstr;

// A grasp frame from its approach and closing directions (z = x cross y).
RigidTransform GraspFrame(const Vector3d& approach, const Vector3d& closing,
                          const Vector3d& center) {
  Eigen::Matrix3d r;
  r.col(0) = approach.normalized();
  r.col(1) = closing.normalized();
  r.col(2) = r.col(0).cross(r.col(1));
  return RigidTransform(r, center);
}

// A 5 cm cube "crate/lid" centred over (0.55, 0.05) on the table (mass from the default density).
Scenario BoxScenario() {
  absl::StatusOr<Scenario> s =
      ParseScenarioJson(test_scenes::TwoObjectScenario(0.55, 0.05, 0.05), "box scene");
  EXPECT_TRUE(s.ok()) << s.status();
  return *std::move(s);
}

// Top down onto the cube's centre, closing along W's y, opened to 7 cm.
GraspPose TopDownBoxGrasp(const Vector3d& offset = Vector3d::Zero()) {
  return {GraspFrame(-Vector3d::UnitZ(), Vector3d::UnitY(), Vector3d(0.55, 0.05, 0.025) + offset),
          0.07};
}

TEST(LiftCheckTest, TopDownGraspLiftsTheBox) {
  const Scenario s = BoxScenario();
  absl::StatusOr<LiftOutcome> outcome = CheckLift(s.scene, TopDownBoxGrasp());
  ASSERT_TRUE(outcome.ok()) << outcome.status();
  EXPECT_TRUE(outcome->success) << outcome->detail;
  EXPECT_EQ(outcome->failure, LiftFailure::kNone);
  EXPECT_GT(outcome->rise_m, 0.10);
  EXPECT_EQ(outcome->object_name, "crate");
  EXPECT_THAT(outcome->touched_labels, ::testing::ElementsAre(*s.scene.LabelOf("crate/lid")));
  EXPECT_TRUE(outcome->approach_touched_labels.empty());
  for (const std::vector<int>& pad : outcome->closed_finger_labels) {
    EXPECT_THAT(pad, ::testing::ElementsAre(*s.scene.LabelOf("crate/lid")));
  }
  // The success was judged after the whole hold, not at the top of the lift.
  EXPECT_GT(outcome->simulated_s, LiftOptions().hold_s + 0.5);
}

// A hand driven sideways into the pen cup of the demo scene (a grasp the MLLM* baseline once
// chose) makes MuJoCo unstable at the 2 ms step: the checker simulates it again at a finer step
// and gives the outcome it finds there instead of failing.
TEST(LiftCheckTest, AnUnstableSimulationIsRepeatedAtAFinerStep) {
  absl::StatusOr<Scenario> s = LoadScenario("office_supplies");
  ASSERT_TRUE(s.ok()) << s.status();
  Eigen::Matrix3d r;
  r << -0.8199506402015686, 0.57233309745788574, 0.010760786011815071, -0.5724148154258728,
      -0.81993287801742554, -0.0071702734567224979, 0.0047193369828164586, -0.012038902379572392,
      0.9999164342880249;
  const GraspPose grasp{
      RigidTransform(r, Vector3d(0.63254541243391482, 0.094613286374031574, 0.15325798463060109)),
      0.031833519218489523};
  absl::StatusOr<LiftOutcome> outcome = CheckLift(s->scene, grasp);
  ASSERT_TRUE(outcome.ok()) << outcome.status();
  EXPECT_THAT(outcome->detail, HasSubstr("(simulated at a 1 ms step: unstable at 2 ms)"));
}

// A planned grasp's fingertips reach depth_m beyond its origin: the checked hand's TCP lies
// depth_m - FingertipsBeyondTcp() along the approach from it, the rotation kept.
TEST(LiftCheckTest, HandPoseForGraspPutsTheFingertipsAtTheGraspsDepth) {
  EXPECT_NEAR(FingertipsBeyondTcp(), 0.009, 1e-12);
  const RigidTransform X_WG = TopDownBoxGrasp().X_WG;
  const RigidTransform hand = HandPoseForGrasp(X_WG, 0.02);
  EXPECT_TRUE(hand.rotation().isApprox(X_WG.rotation()));
  EXPECT_TRUE(hand.translation().isApprox(X_WG.translation() - 0.011 * Vector3d::UnitZ()));
  // The fingertips 2 cm below the origin, 7 mm above the table: the box lifts.
  absl::StatusOr<LiftOutcome> outcome =
      CheckLift(BoxScenario().scene,
                {HandPoseForGrasp(TopDownBoxGrasp(Vector3d(0, 0, 0.002)).X_WG, 0.02), 0.07});
  ASSERT_TRUE(outcome.ok()) << outcome.status();
  EXPECT_TRUE(outcome->success) << outcome->detail;
}

TEST(LiftCheckTest, AHeavySlipperyBoxSlipsOut) {
  // 3 kg at friction 0.1: two pads at 70 N hold 14 N, the box weighs 29 N. The same grasp lifts
  // the light box above, so what fails is the scene's mass and friction.
  point2act::v1::Scene proto = BoxScenario().scene.proto();
  point2act::v1::Part* lid = proto.mutable_objects(0)->mutable_parts(0);
  lid->set_mass(3);
  lid->set_friction(0.1);
  absl::StatusOr<SceneModel> scene = SceneModel::Create(proto);
  ASSERT_TRUE(scene.ok()) << scene.status();
  absl::StatusOr<LiftOutcome> outcome = CheckLift(*scene, TopDownBoxGrasp());
  ASSERT_TRUE(outcome.ok()) << outcome.status();
  EXPECT_FALSE(outcome->success);
  EXPECT_EQ(outcome->failure, LiftFailure::kSlipped) << outcome->detail;
  EXPECT_EQ(outcome->object_name, "crate");
  EXPECT_LT(outcome->rise_m, 0.05);
}

TEST(LiftCheckTest, GraspBesideTheBoxTouchesNothing) {
  const Scenario s = BoxScenario();
  // 5 cm along the finger height: the fingers come down 1.5 cm clear of the cube's side.
  absl::StatusOr<LiftOutcome> outcome = CheckLift(s.scene, TopDownBoxGrasp(Vector3d(0.05, 0, 0)));
  ASSERT_TRUE(outcome.ok()) << outcome.status();
  EXPECT_FALSE(outcome->success);
  EXPECT_EQ(outcome->failure, LiftFailure::kNoContact) << outcome->detail;
  EXPECT_TRUE(outcome->touched_labels.empty());
  EXPECT_TRUE(outcome->closed_finger_labels[0].empty() && outcome->closed_finger_labels[1].empty());
  EXPECT_EQ(outcome->object_index, -1);
}

TEST(LiftCheckTest, GraspIntoTheTableIsACollision) {
  const Scenario s = BoxScenario();
  // The grasp centre 2 cm under the table top: the finger tips meet it on the way down.
  absl::StatusOr<LiftOutcome> outcome =
      CheckLift(s.scene, TopDownBoxGrasp(Vector3d(0.1, 0, -0.045)));
  ASSERT_TRUE(outcome.ok()) << outcome.status();
  EXPECT_EQ(outcome->failure, LiftFailure::kCollision) << outcome->detail;
  EXPECT_THAT(outcome->detail, HasSubstr("table/top"));
}

TEST(LiftCheckTest, TooNarrowOpeningCollidesWithTheBoxTop) {
  const Scenario s = BoxScenario();
  GraspPose grasp = TopDownBoxGrasp();
  grasp.width = 0.03;  // narrower than the 5 cm cube: the fingers land on its top
  absl::StatusOr<LiftOutcome> outcome = CheckLift(s.scene, grasp);
  ASSERT_TRUE(outcome.ok()) << outcome.status();
  EXPECT_FALSE(outcome->success);
  EXPECT_EQ(outcome->failure, LiftFailure::kCollision) << outcome->detail;
  EXPECT_THAT(outcome->approach_touched_labels, ::testing::Contains(*s.scene.LabelOf("crate/lid")));
}

// Top down onto the upper bar of a mug's handle, closing across the handle's plane, with the
// pads just outside the mug's body.
GraspPose MugHandleGrasp(const SceneModel& scene, const std::string& mug) {
  const int handle = *scene.LabelOf(mug + "/handle");
  const int body = *scene.LabelOf(mug + "/body");
  const PlacedPrimitive* top = nullptr;
  for (int k : scene.PartOfLabel(handle).primitive_indices) {
    const PlacedPrimitive& p = scene.primitives()[k];
    if (top == nullptr || p.X_WP.translation().z() > top->X_WP.translation().z()) top = &p;
  }
  const PlacedPrimitive& cup = scene.primitives()[scene.PartOfLabel(body).primitive_indices[0]];
  Vector3d outward = top->X_WP.rotation().col(2);  // the bar's axis
  const Vector3d axis_point = cup.X_WP.translation();
  Vector3d radial = top->X_WP.translation() - axis_point;
  radial.z() = 0;
  if (outward.dot(radial) < 0) outward = -outward;
  // The pads (2 cm wide along the bar) 4 mm clear of the body.
  const double from_axis = cup.shape.radius + 0.01 + 0.004;
  Vector3d center = axis_point + from_axis * radial.normalized();
  center.z() = top->X_WP.translation().z();
  return {GraspFrame(-Vector3d::UnitZ(), Vector3d::UnitZ().cross(outward), center), 0.04};
}

TEST(LiftCheckTest, GraspOnAMugHandleLiftsTheMug) {
  absl::StatusOr<Scenario> s = LoadBuiltinScenario("breakfast_table");
  ASSERT_TRUE(s.ok()) << s.status();
  absl::StatusOr<LiftOutcome> outcome = CheckLift(s->scene, MugHandleGrasp(s->scene, "red_mug"));
  ASSERT_TRUE(outcome.ok()) << outcome.status();
  EXPECT_TRUE(outcome->success) << outcome->detail;
  EXPECT_EQ(outcome->object_name, "red_mug");
  EXPECT_GT(outcome->rise_m, 0.10);
  EXPECT_THAT(outcome->touched_labels, ::testing::ElementsAre(*s->scene.LabelOf("red_mug/handle")));
  // Both pads hold the handle once closed: what the benchmark's Part needs.
  for (const std::vector<int>& pad : outcome->closed_finger_labels) {
    EXPECT_THAT(pad, ::testing::ElementsAre(*s->scene.LabelOf("red_mug/handle")));
  }
}

TEST(LiftCheckTest, RepeatsExactly) {
  absl::StatusOr<Scenario> s = LoadBuiltinScenario("breakfast_table");
  ASSERT_TRUE(s.ok()) << s.status();
  const GraspPose grasp = MugHandleGrasp(s->scene, "red_mug");
  absl::StatusOr<LiftOutcome> a = CheckLift(s->scene, grasp);
  absl::StatusOr<LiftOutcome> b = CheckLift(s->scene, grasp);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->success, b->success);
  EXPECT_EQ(a->failure, b->failure);
  EXPECT_EQ(a->rise_m, b->rise_m);  // bit for bit
  EXPECT_EQ(a->touched_labels, b->touched_labels);
  EXPECT_EQ(a->detail, b->detail);
}

TEST(LiftCheckTest, AReusedCheckerForgetsEarlierGrasps) {
  absl::StatusOr<Scenario> s = LoadBuiltinScenario("breakfast_table");
  ASSERT_TRUE(s.ok()) << s.status();
  const GraspPose mug = MugHandleGrasp(s->scene, "red_mug");
  // Another orientation and a collision in between: the hand on another pose, objects pushed.
  const GraspPose other = {
      GraspFrame(Vector3d(1, 0, -1), Vector3d::UnitY(), mug.X_WG.translation()), 0.08};
  absl::StatusOr<LiftOutcome> fresh = CheckLift(s->scene, mug);
  absl::StatusOr<LiftChecker> checker = LiftChecker::Create(s->scene);
  ASSERT_TRUE(fresh.ok() && checker.ok());
  absl::StatusOr<LiftOutcome> first = checker->Check(mug);
  absl::StatusOr<LiftOutcome> between = checker->Check(other);
  absl::StatusOr<LiftOutcome> again = checker->Check(mug);
  ASSERT_TRUE(first.ok() && between.ok() && again.ok());
  EXPECT_NE(between->detail, first->detail);
  for (const LiftOutcome* o : {&*first, &*again}) {
    EXPECT_TRUE(o->success) << o->detail;
    EXPECT_EQ(o->rise_m, fresh->rise_m);
    EXPECT_EQ(o->touched_labels, fresh->touched_labels);
    EXPECT_EQ(o->simulated_s, fresh->simulated_s);
  }
}

TEST(LiftCheckTest, RejectsBadGraspsNamingTheField) {
  const Scenario s = BoxScenario();
  GraspPose sheared = TopDownBoxGrasp();
  Eigen::Matrix3d r = sheared.X_WG.rotation();
  r(0, 1) += 0.2;
  sheared.X_WG = RigidTransform(r, sheared.X_WG.translation());
  GraspPose reflected = TopDownBoxGrasp();
  reflected.X_WG = RigidTransform(-reflected.X_WG.rotation(), reflected.X_WG.translation());
  GraspPose wide = TopDownBoxGrasp();
  wide.width = 0.09;
  GraspPose nan = TopDownBoxGrasp();
  nan.X_WG = RigidTransform(nan.X_WG.rotation(),
                            Vector3d(0.5, std::numeric_limits<double>::quiet_NaN(), 0.02));
  GraspPose nan_width = TopDownBoxGrasp();
  nan_width.width = std::numeric_limits<double>::quiet_NaN();
  for (auto [grasp, field] :
       {std::pair{sheared, "grasp.X_WG.rotation"}, std::pair{reflected, "grasp.X_WG.rotation"},
        std::pair{wide, "grasp.width"}, std::pair{nan, "grasp.X_WG.translation"},
        std::pair{nan_width, "grasp.width"}}) {
    absl::StatusOr<LiftOutcome> outcome = CheckLift(s.scene, grasp);
    EXPECT_EQ(outcome.status().code(), absl::StatusCode::kInvalidArgument) << field;
    EXPECT_THAT(outcome.status().message(), HasSubstr(field));
  }
  LiftOptions options;
  options.timestep_s = 0;
  absl::StatusOr<LiftOutcome> outcome = CheckLift(s.scene, TopDownBoxGrasp(), options);
  EXPECT_EQ(outcome.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(outcome.status().message(), HasSubstr("options.timestep_s"));
  EXPECT_THAT(CheckLift(s.scene, wide).status().message(), HasSubstr("0.09"));
}

}  // namespace
}  // namespace p2a::sim
