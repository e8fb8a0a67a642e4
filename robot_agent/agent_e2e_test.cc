// The robot agent, the grounding server and the pointing proxy (oracle) on loopback: the agent
// scans with the simulated camera and arm, the server grounds, the agent executes the best grasp,
// and the fingers close on the part the prompt names (ground truth from the scene), lifting it in
// the physics check where MuJoCo is built.
#include <gtest/gtest.h>

#include <algorithm>

#include "common/geometry/scan_planner.h"
#include "proto/api_convert.h"
#include "robot_agent/agent.h"
#include "robot_agent/arm/sim_arm.h"
#include "robot_agent/camera/sim_camera.h"
#include "robot_agent/executor.h"
#include "server/testing/loopback_stack.h"
#include "sim/ground_truth.h"
#include "sim/scenario.h"

namespace p2a::agent {
namespace {

namespace v1 = point2act::v1;

struct Case {
  std::string scenario;
  std::string prompt;
};

class AgentEndToEndTest : public ::testing::TestWithParam<Case> {};

TEST_P(AgentEndToEndTest, ExecutedGraspClosesOnTheTargetPart) {
  const Case& c = GetParam();
  absl::StatusOr<sim::Scenario> scenario = sim::LoadBuiltinScenario(c.scenario);
  ASSERT_TRUE(scenario.ok()) << scenario.status();
  const auto prompt = std::find_if(scenario->prompts.begin(), scenario->prompts.end(),
                                   [&](const sim::Prompt& p) { return p.text == c.prompt; });
  ASSERT_NE(prompt, scenario->prompts.end()) << c.prompt;

  server::testing::LoopbackOptions options;
  options.oracle.latency_s = 0.05;
  absl::StatusOr<std::unique_ptr<server::testing::LoopbackStack>> stack =
      server::testing::LoopbackStack::Start(std::move(options));
  ASSERT_TRUE(stack.ok()) << stack.status();

  SimArmOptions arm_options;
  arm_options.time_scale = 0;
  SimArm arm(arm_options);
  const RigidTransform X_FC = DefaultHandEye();
  const PinholeCamera intrinsics = *D435iColorCamera(640, 360);
  SimCamera camera(&scenario->scene, intrinsics,
                   [&]() -> absl::StatusOr<CameraPose> {
                     return CameraPose::FromWorldFromCamera(*arm.FlangePose() * X_FC);
                   },
                   {.enabled = true});
  RobotAgent agent(&camera, &arm, X_FC, (*stack)->channel());
  TaskSpec task;
  task.config = server::testing::SimConfig(*scenario, {c.prompt}, intrinsics);
  int points_events = 0;
  TaskCallbacks callbacks;
  callbacks.on_event = [&](const v1::GroundEvent& e) { points_events += e.has_points(); };
  absl::StatusOr<TaskReport> report = agent.RunTask(task, callbacks);
  ASSERT_TRUE(report.ok()) << c.scenario << ": " << report.status();
  EXPECT_EQ(report->frames_sent + report->views_skipped, 10);
  EXPECT_EQ(points_events, report->frames_sent);
  ASSERT_TRUE(report->execution.has_value());
  // The best grasp, or the first after it whose poses the arm reaches (the pre-grasp is 10 cm
  // back along the approach: a far grasp's may lie beyond the Panda's 0.855 m).
  const int executed = report->executed_grasp;
  ASSERT_GE(executed, 0);
  ASSERT_LT(executed, report->result.grasps_size());
  for (int i = 0; i < executed; ++i) {
    absl::StatusOr<GraspTargets> skipped = GraspTargetsFromProto(report->result.grasps(i));
    ASSERT_TRUE(skipped.ok());
    EXPECT_FALSE(CheckFlangeTarget(skipped->X_WF_pregrasp, arm_options.reach).ok() &&
                 CheckFlangeTarget(skipped->X_WF, arm_options.reach).ok())
        << "grasp " << i << " is within reach but was skipped";
  }
  const v1::Grasp& grasp = report->result.grasps(executed);
  EXPECT_TRUE(GraspOnPrompt(grasp, task.min_grasp_relevancy));

  // Where the fingers closed: the executed grasp's contact centre, on the target part.
  const RigidTransform X_WG = *RigidTransformFromProto(grasp.x_wg(), "X_WG");
  double distance = INFINITY;
  for (int label : prompt->target_labels) {
    distance = std::min(distance, sim::DistanceToPart(scenario->scene, label, X_WG.translation()));
  }
  EXPECT_LT(distance, 0.01) << c.scenario << ": '" << c.prompt << "'";
  // The arm ended 10 cm above where it closed.
  EXPECT_NEAR(arm.FlangePose()->translation().z(),
              RigidTransformFromProto(grasp.x_wf(), "X_WF")->translation().z() + 0.1, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Scenarios, AgentEndToEndTest,
                         ::testing::Values(Case{"breakfast_table", "the handle of the red mug"},
                                           Case{"monitor_desk", "the cap of the water bottle"},
                                           Case{"packing_box", "the fruit"}),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           return info.param.scenario;
                         });

// The task library's handover and pick and place through the agent: the task's grasp, then the
// hand at the handover pose, or put down at the first place pose and backed off above it.
TEST(AgentTasksTest, HandoverAndPickPlaceRunAfterTheirGrasp) {
  server::testing::LoopbackOptions options;
  options.oracle.latency_s = 0.05;
  absl::StatusOr<std::unique_ptr<server::testing::LoopbackStack>> stack =
      server::testing::LoopbackStack::Start(std::move(options));
  ASSERT_TRUE(stack.ok()) << stack.status();
  for (const char* name : {"handover_knife", "place_cup_coaster"}) {
    SCOPED_TRACE(name);
    const sim::Scenario scenario = sim::LoadBuiltinScenario(name).value();
    const sim::Task& t = scenario.tasks.front();
    SimArmOptions arm_options;
    arm_options.time_scale = 0;
    SimArm arm(arm_options);
    const RigidTransform X_FC = DefaultHandEye();
    const PinholeCamera intrinsics = *D435iColorCamera(640, 360);
    SimCamera camera(&scenario.scene, intrinsics,
                     [&]() -> absl::StatusOr<CameraPose> {
                       return CameraPose::FromWorldFromCamera(*arm.FlangePose() * X_FC);
                     },
                     {.enabled = true});
    RobotAgent agent(&camera, &arm, X_FC, (*stack)->channel());
    TaskSpec task;
    task.config = server::testing::SimConfig(
        scenario, {scenario.prompts[t.grasp_prompt].text, scenario.prompts[t.second_prompt].text},
        intrinsics);
    if (t.kind == sim::Task::Kind::kHandover) {
      v1::Vec3* human = task.config.mutable_task()->mutable_handover()->mutable_human_p_w();
      human->set_x(t.human_W.x());
      human->set_y(t.human_W.y());
      human->set_z(t.human_W.z());
    } else {
      task.config.mutable_task()->mutable_pick_place();
    }
    absl::StatusOr<TaskReport> report = agent.RunTask(task);
    ASSERT_TRUE(report.ok()) << report.status();
    ASSERT_TRUE(report->execution.has_value());
    std::vector<std::string> steps;
    for (const ExecutionStep& s : report->execution->steps) steps.push_back(s.name);
    const v1::TaskResult& planned = report->result.task();
    const RigidTransform X_WF = *arm.FlangePose();
    if (t.kind == sim::Task::Kind::kHandover) {
      EXPECT_EQ(report->executed_grasp, planned.handover().grasp_index());
      EXPECT_EQ(steps.back(), "handover");
      EXPECT_TRUE(X_WF.translation().isApprox(
          RigidTransformFromProto(planned.handover().x_wf(), "X_WF")->translation(), 1e-9));
      EXPECT_GT(planned.handover().angle_rad(), M_PI / 2);
    } else {
      EXPECT_EQ(report->executed_grasp, planned.pick_place().grasp_index());
      ASSERT_GE(steps.size(), 4u);
      EXPECT_EQ(std::vector<std::string>(steps.end() - 4, steps.end()),
                (std::vector<std::string>{"preplace", "place", "release", "retreat"}));
      // Backed off from where it released, 8 cm up along the table's normal as the server
      // found it.
      const RigidTransform placed =
          *RigidTransformFromProto(planned.pick_place().places(0).x_wf(), "X_WF");
      const v1::Vec3& n = report->result.support_plane().normal_w();
      const Eigen::Vector3d up(n.x(), n.y(), n.z());
      EXPECT_NEAR(up.norm(), 1, 1e-9);
      EXPECT_GT(up.z(), std::cos(2 * M_PI / 180));  // the simulated table is level
      EXPECT_LT((X_WF.translation() - placed.translation() - 0.08 * up).norm(), 1e-9);
    }
  }
}

}  // namespace
}  // namespace p2a::agent
