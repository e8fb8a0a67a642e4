#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <fstream>
#include <opencv2/core.hpp>

#include "common/geometry/scan_planner.h"
#include "proto/api_convert.h"
#include "robot_agent/arm/cartesian_motion.h"
#include "robot_agent/arm/sim_arm.h"
#include "robot_agent/camera/sim_camera.h"
#include "robot_agent/executor.h"
#include "sim/ground_truth.h"
#include "sim/scenario.h"

namespace p2a::agent {
namespace {

RigidTransform Down(const Eigen::Vector3d& p) {
  return RigidTransform(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix(), p);
}

SimArmOptions Instant() {
  SimArmOptions options;
  options.time_scale = 0;
  return options;
}

TEST(SimArmTest, MovesTakeTheArmsTimeAndStayInReach) {
  SimArm arm(Instant());
  const RigidTransform start = *arm.FlangePose();
  const RigidTransform target = Down(start.translation() + Eigen::Vector3d(0.25, 0, 0));
  ASSERT_TRUE(arm.MoveFlangeTo(target).ok());
  // 0.25 m with a minimum-jerk profile peaking at 0.25 m/s (1.875 s), plus settling.
  EXPECT_NEAR(arm.elapsed_s(), 1.975, 1e-9);
  EXPECT_TRUE(arm.FlangePose()->translation().isApprox(target.translation()));
  // Out of reach and below the table: refused, the arm stays where it was.
  const absl::Status far = arm.MoveFlangeTo(Down({1.2, 0, 0.3}));
  EXPECT_EQ(far.code(), absl::StatusCode::kOutOfRange);
  EXPECT_NE(far.message().find("X_WF"), std::string::npos) << far;
  EXPECT_EQ(arm.MoveFlangeTo(Down({0.5, 0, -0.01})).code(), absl::StatusCode::kOutOfRange);
  EXPECT_TRUE(arm.FlangePose()->translation().isApprox(target.translation()));
  EXPECT_EQ(arm.OpenGripper(0.09).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(arm.Grasp(0.02, 0, 40).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(CartesianMotionTest, StartsAndEndsAtRestWithinItsLimits) {
  const RigidTransform start = Down({0.4, -0.1, 0.3});
  const RigidTransform goal(
      Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitZ()).toRotationMatrix() * start.rotation(),
      {0.55, 0.1, 0.2});
  MotionLimits limits;
  limits.linear_speed_mps = 0.1;
  limits.angular_speed_rps = 0.5;
  limits.linear_accel_mps2 = 0.5;
  limits.angular_accel_rps2 = 1.0;
  const CartesianMotion motion(start, goal, limits);
  const double distance = start.DistanceTo(goal);
  // Speed-bound here: 1.875 * 0.2693 m / 0.1 m/s.
  ASSERT_NEAR(motion.duration_s(), CartesianMotion::kPeakSpeed * distance / 0.1, 1e-12);
  EXPECT_TRUE(motion.PoseAt(0).IsApprox(start, 1e-12));
  EXPECT_TRUE(motion.PoseAt(motion.duration_s()).IsApprox(goal, 1e-12));
  EXPECT_TRUE(motion.PoseAt(motion.duration_s() + 1).IsApprox(goal, 1e-12));
  // Sampled at the Panda's 1 kHz: speeds and accelerations within the limits, at rest at the ends.
  const double dt = 1e-3;
  double peak_v = 0, peak_w = 0, peak_a = 0;
  std::vector<double> v;
  for (double t = 0; t < motion.duration_s(); t += dt) {
    const RigidTransform a = motion.PoseAt(t), b = motion.PoseAt(t + dt);
    v.push_back(a.DistanceTo(b) / dt);
    peak_v = std::max(peak_v, v.back());
    peak_w = std::max(peak_w, a.AngleTo(b) / dt);
    // Straight line: every pose lies on the segment.
    const Eigen::Vector3d d = (goal.translation() - start.translation()).normalized();
    const Eigen::Vector3d off = a.translation() - start.translation();
    EXPECT_LT((off - off.dot(d) * d).norm(), 1e-9);
  }
  for (size_t i = 1; i < v.size(); ++i) peak_a = std::max(peak_a, std::abs(v[i] - v[i - 1]) / dt);
  EXPECT_LE(peak_v, 0.1 + 1e-6);
  EXPECT_GT(peak_v, 0.099);  // the limit is used, not undershot
  EXPECT_LE(peak_w, 0.5 + 1e-6);
  EXPECT_LE(peak_a, 0.5 + 1e-3);
  EXPECT_LT(v.front(), 1e-4);
  EXPECT_LT(v.back(), 1e-3);
  // A short move is acceleration-bound.
  const CartesianMotion hop(
      start, RigidTransform(start.rotation(), start.translation() + Eigen::Vector3d(0, 0, 0.001)),
      limits);
  EXPECT_NEAR(hop.duration_s(), std::sqrt(CartesianMotion::kPeakAccel * 0.001 / 0.5), 1e-12);
  EXPECT_EQ(CartesianMotion(start, start, limits).duration_s(), 0);
}

TEST(CartesianMotionTest, FlangeTargetsOutsideThePandasReachAreRefused) {
  EXPECT_TRUE(CheckFlangeTarget(Down({0.5, 0, 0.3}), {}).ok());
  const absl::Status far = CheckFlangeTarget(Down({1.2, 0, 0.3}), {});
  EXPECT_EQ(far.code(), absl::StatusCode::kOutOfRange);
  EXPECT_NE(far.message().find("beyond the reach"), std::string::npos) << far;
  EXPECT_EQ(CheckFlangeTarget(Down({0.5, 0, 0.01}), {}).code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(CheckFlangeTarget(Down({NAN, 0, 0.3}), {}).code(), absl::StatusCode::kInvalidArgument);
}

TEST(SimCameraTest, RendersFromTheArmThroughTheHandEye) {
  absl::StatusOr<sim::Scenario> scenario = sim::LoadBuiltinScenario("office_supplies");
  ASSERT_TRUE(scenario.ok()) << scenario.status();
  SimArm arm(Instant());
  const RigidTransform X_FC = DefaultHandEye();
  absl::StatusOr<std::vector<CameraPose>> views = PlanScan(ScanOptionsForWorkspace(
      scenario->scene.workspace_W().min(), scenario->scene.workspace_W().max()));
  ASSERT_TRUE(views.ok());
  SimCamera camera(&scenario->scene, *D435iColorCamera(320, 180),
                   [&]() -> absl::StatusOr<CameraPose> {
                     absl::StatusOr<RigidTransform> X_WF = arm.FlangePose();
                     if (!X_WF.ok()) return X_WF.status();
                     return CameraPose::FromWorldFromCamera(*X_WF * X_FC);
                   },
                   {});
  const std::vector<RigidTransform> targets = ScanFlangeTargets(*views, X_FC);
  ASSERT_TRUE(arm.MoveFlangeTo(targets[0]).ok());
  absl::StatusOr<CameraCapture> capture = camera.Capture();
  ASSERT_TRUE(capture.ok()) << capture.status();
  // The capture equals a render from the planned camera pose: the hand-eye chain is right.
  absl::StatusOr<sim::RenderedView> expected =
      sim::Render(scenario->scene, capture->camera, (*views)[0]);
  ASSERT_TRUE(expected.ok());
  EXPECT_EQ(cv::norm(capture->depth, expected->depth, cv::NORM_INF), 0.0);
  EXPECT_GT(capture->capture_time_s, 1.7e9);
}

point2act::v1::Grasp DownGrasp(const Eigen::Vector3d& contact_W, double width) {
  // A top-down grasp: flange 0.1034 + 0.02 m above the contact; TCP at the fingertips.
  const RigidTransform X_WT = Down(contact_W);
  const RigidTransform X_FT = RigidTransform::FromTranslation({0, 0, 0.1034});
  const RigidTransform X_WF = X_WT * X_FT.inverse();
  const RigidTransform X_WT_pre = RigidTransform::FromTranslation({0, 0, 0.1}) * X_WT;
  point2act::v1::Grasp grasp;
  *grasp.mutable_x_wt() = RigidTransformToProto(X_WT);
  *grasp.mutable_x_wf() = RigidTransformToProto(X_WF);
  *grasp.mutable_x_wt_pregrasp() = RigidTransformToProto(X_WT_pre);
  grasp.set_width_m(width);
  return grasp;
}

TEST(ExecutorTest, OpensApproachesClosesAndLifts) {
  const Eigen::Vector3d contact(0.55, 0.05, 0.03);
  absl::StatusOr<GraspTargets> targets = GraspTargetsFromProto(DownGrasp(contact, 0.03));
  ASSERT_TRUE(targets.ok()) << targets.status();
  // The pre-grasp flange pose is 10 cm above the closing pose.
  EXPECT_TRUE(targets->X_WF_pregrasp.translation().isApprox(
      targets->X_WF.translation() + Eigen::Vector3d(0, 0, 0.1), 1e-9));
  SimArm arm(Instant());
  double closed_at_z = 0;
  arm.SetGraspObserver([&](const RigidTransform& X_WF, double width) -> absl::StatusOr<bool> {
    closed_at_z = X_WF.translation().z();
    return width == 0.03;
  });
  absl::StatusOr<ExecutionReport> report = ExecuteGrasp(arm, *targets);
  ASSERT_TRUE(report.ok()) << report.status();
  std::vector<std::string> steps;
  for (const ExecutionStep& s : report->steps) steps.push_back(s.name);
  EXPECT_EQ(steps, (std::vector<std::string>{"open", "pregrasp", "approach", "close", "lift"}));
  EXPECT_NEAR(closed_at_z, contact.z() + 0.1034, 1e-9);
  EXPECT_NEAR(arm.FlangePose()->translation().z(), contact.z() + 0.1034 + 0.1, 1e-9);
  const std::vector<RigidTransform> path = arm.trajectory();
  ASSERT_EQ(path.size(), 4u);  // home, pre-grasp, grasp, lifted
  // The report says what the arm's gripper tells: held here, not held for another width.
  EXPECT_EQ(report->holding, std::optional<bool>(true));
  absl::StatusOr<GraspTargets> wider = GraspTargetsFromProto(DownGrasp(contact, 0.05));
  ASSERT_TRUE(wider.ok());
  EXPECT_EQ(ExecuteGrasp(arm, *wider)->holding, std::optional<bool>(false));
  SimArm blind(Instant());  // no observer: the arm cannot tell
  EXPECT_EQ(ExecuteGrasp(blind, *targets)->holding, std::nullopt);
  // A grasp out of reach fails at the step that cannot be made, and says so.
  absl::StatusOr<GraspTargets> far = GraspTargetsFromProto(DownGrasp({1.3, 0, 0.03}, 0.03));
  ASSERT_TRUE(far.ok());
  absl::StatusOr<ExecutionReport> failed = ExecuteGrasp(arm, *far);
  EXPECT_EQ(failed.status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_NE(failed.status().message().find("pregrasp"), std::string::npos) << failed.status();
}

bool Same(const RigidTransform& a, const RigidTransform& b) {
  return (a.matrix() - b.matrix()).norm() < 1e-9;
}

// A cancel seen once the arm has closed in: no further step runs, the gripper opens fully and the
// flange backs off along the approach to the pre-grasp pose, and nothing moves after that.
TEST(ExecutorTest, CancelAfterTheApproachOpensAndRetreats) {
  absl::StatusOr<GraspTargets> targets = GraspTargetsFromProto(DownGrasp({0.55, 0.05, 0.03}, 0.03));
  ASSERT_TRUE(targets.ok()) << targets.status();
  SimArm arm(Instant());
  bool closed = false;
  arm.SetGraspObserver([&](const RigidTransform&, double) -> absl::StatusOr<bool> {
    closed = true;
    return true;
  });
  ExecuteOptions options;
  size_t poses_when_cancelled = 0;
  options.cancelled = [&] {
    if (poses_when_cancelled == 0 && Same(*arm.FlangePose(), targets->X_WF)) {
      poses_when_cancelled = arm.trajectory().size();
    }
    return poses_when_cancelled > 0;
  };
  absl::StatusOr<ExecutionReport> report = ExecuteGrasp(arm, *targets, options);
  EXPECT_EQ(report.status().code(), absl::StatusCode::kCancelled);
  EXPECT_NE(report.status().message().find("before step 'close'"), std::string::npos)
      << report.status();
  EXPECT_FALSE(closed) << "the gripper closed after the cancel";
  EXPECT_DOUBLE_EQ(arm.gripper_width_m(), 0.08);
  const std::vector<RigidTransform> path = arm.trajectory();
  ASSERT_EQ(path.size(), poses_when_cancelled + 1) << "one retreat move, nothing else";
  EXPECT_TRUE(Same(path.back(), targets->X_WF_pregrasp));
}

// A cancel before the approach: the arm is clear of the object, so it only opens and stays.
TEST(ExecutorTest, CancelBeforeTheApproachStaysAndOpens) {
  absl::StatusOr<GraspTargets> targets = GraspTargetsFromProto(DownGrasp({0.55, 0.05, 0.03}, 0.03));
  ASSERT_TRUE(targets.ok()) << targets.status();
  SimArm arm(Instant());
  ExecuteOptions options;
  options.cancelled = [&] { return arm.trajectory().size() == 2; };  // at the pre-grasp pose
  absl::StatusOr<ExecutionReport> report = ExecuteGrasp(arm, *targets, options);
  EXPECT_EQ(report.status().code(), absl::StatusCode::kCancelled);
  EXPECT_NE(report.status().message().find("before step 'approach'"), std::string::npos)
      << report.status();
  EXPECT_DOUBLE_EQ(arm.gripper_width_m(), 0.08);
  ASSERT_EQ(arm.trajectory().size(), 2u);
  EXPECT_TRUE(Same(*arm.FlangePose(), targets->X_WF_pregrasp));
}

TEST(ExecutorTest, BadGraspAndHandEyeFilesNameTheField) {
  point2act::v1::Grasp grasp = DownGrasp({0.5, 0, 0.03}, 0.03);
  grasp.mutable_x_wf()->mutable_rotation()->set_w(0.2);
  absl::StatusOr<GraspTargets> bad = GraspTargetsFromProto(grasp);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("grasp.X_WF"), std::string::npos) << bad.status();

  const std::string path = ::testing::TempDir() + "/hand_eye.json";
  std::ofstream(path) << R"({"translation": {"x": 0.06, "y": 0, "z": 0.04},
                             "rotation": {"w": 1, "x": 0, "y": 0, "z": 0}})";
  absl::StatusOr<RigidTransform> X_FC = LoadHandEye(path);
  ASSERT_TRUE(X_FC.ok()) << X_FC.status();
  EXPECT_TRUE(X_FC->translation().isApprox(Eigen::Vector3d(0.06, 0, 0.04)));
  std::ofstream(path) << R"({"translation": {"x": 0.06}, "rotation": {"w": 3}})";
  EXPECT_EQ(LoadHandEye(path).status().code(), absl::StatusCode::kInvalidArgument);
  std::ofstream(path) << "{not json";
  EXPECT_EQ(LoadHandEye(path).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(LoadHandEye(path + ".missing").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace p2a::agent
