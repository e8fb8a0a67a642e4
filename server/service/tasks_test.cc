// Safe handover and pick and place end to end: the task library's scenes rendered,
// grounded with two prompts on the server (oracle MLLM at its default error preset behind the
// proxy), and the planned handovers and placements judged against the simulator's true geometry
// (sim/task_judge.h); and the task's errors at the gRPC edge.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "absl/strings/match.h"
#include "common/geometry/scan_planner.h"
#include "server/testing/loopback_stack.h"
#include "sim/ground_truth.h"
#include "sim/task_judge.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

class TasksTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    testing::LoopbackOptions options;
    options.oracle = sim::OraclePreset("default").value();
    // The task stage under test, not the MLLM's misreadings (p2a-bench tasks measures those).
    options.oracle.correlation = 0;
    options.oracle.latency_s = 0;
    stack_ = testing::LoopbackStack::Start(std::move(options)).value().release();
    library_ =
        new std::vector<sim::Scenario>(sim::LoadBuiltinTaskLibrary(sim::Split::kAll).value());
    camera_ = new PinholeCamera(D435iColorCamera().value());
  }
  static void TearDownTestSuite() {
    delete camera_;
    delete library_;
    delete stack_;
  }

  v1::GroundingResult Run(const sim::Scenario& scenario, const sim::Task& task) {
    v1::SessionConfig config = testing::SimConfig(scenario, {}, *camera_);
    sim::SetTask(scenario, task, &config);
    const testing::GroundRun run =
        testing::RunGround(stack_->stub(), config,
                           // The scan p2a-bench tasks grounds: 10 noisy views.
                           testing::ScanFrames(scenario, *camera_, 10, /*depth_noise=*/true));
    EXPECT_TRUE(run.status.ok()) << run.status.error_message();
    return run.result().value_or(v1::GroundingResult());
  }

  static testing::LoopbackStack* stack_;
  static std::vector<sim::Scenario>* library_;
  static PinholeCamera* camera_;
};

testing::LoopbackStack* TasksTest::stack_ = nullptr;
std::vector<sim::Scenario>* TasksTest::library_ = nullptr;
PinholeCamera* TasksTest::camera_ = nullptr;

TEST_F(TasksTest, LibraryHasFourHandoverToolsAndThreePlaceScenes) {
  std::set<std::string> tools;
  int place_scenes = 0;
  for (const sim::Scenario& s : *library_) {
    for (const sim::Task& t : s.tasks) {
      if (t.kind == sim::Task::Kind::kHandover) {
        const int label = s.prompts[t.grasp_prompt].target_labels[0];
        tools.insert(s.scene.objects()[s.scene.PartOfLabel(label).object_index].category);
      }
    }
    place_scenes += s.tasks[0].kind == sim::Task::Kind::kPickPlace;
  }
  EXPECT_GE(tools.size(), 4u);
  EXPECT_TRUE(tools.count("knife") && tools.count("screwdriver") && tools.count("scissors"));
  EXPECT_GE(place_scenes, 3);
  // The grounding library (what p2a-bench localization and grasp run) holds no task scene.
  const std::vector<sim::Scenario> grounding = sim::LoadBuiltinLibrary(sim::Split::kAll).value();
  EXPECT_FALSE(grounding.empty());
  for (const sim::Scenario& s : grounding) EXPECT_TRUE(s.tasks.empty()) << s.name();
}

TEST_F(TasksTest, HandoversHoldTheSafePartAndPointTheDangerousPartAway) {
  int handovers = 0;
  for (const sim::Scenario& scenario : *library_) {
    for (const sim::Task& task : scenario.tasks) {
      if (task.kind != sim::Task::Kind::kHandover) continue;
      SCOPED_TRACE(scenario.name() + " " + task.id);
      ++handovers;
      const v1::GroundingResult result = Run(scenario, task);
      absl::StatusOr<sim::HandoverJudgement> j = sim::JudgeHandover(scenario, task, result);
      ASSERT_TRUE(j.ok()) << j.status();
      EXPECT_TRUE(j->grasp_on_safe_part) << j->detail;
      EXPECT_GT(j->angle_rad, M_PI / 2) << j->detail;
      // The planner's dangerous point (the relevancy-weighted centre of the field's region) on
      // the dangerous part: the MLLM points at its most dangerous end (a blade's tip), so the
      // centre sits there rather than at the part's middle, but never on another part.
      const v1::Vec3& d = result.task().handover().dangerous_p_w();
      double nearest = INFINITY;
      for (int label : scenario.prompts[task.second_prompt].target_labels) {
        nearest = std::min(nearest, sim::DistanceToPart(scenario.scene, label,
                                                        Eigen::Vector3d(d.x(), d.y(), d.z())));
      }
      EXPECT_LT(nearest, 0.01) << j->detail;
    }
  }
  EXPECT_GE(handovers, 8);
}

TEST_F(TasksTest, PlacePosesLieInTheTargetRegionFreeOfCollisions) {
  int tasks = 0;
  for (const sim::Scenario& scenario : *library_) {
    for (const sim::Task& task : scenario.tasks) {
      if (task.kind != sim::Task::Kind::kPickPlace) continue;
      SCOPED_TRACE(scenario.name() + " " + task.id);
      ++tasks;
      const v1::GroundingResult result = Run(scenario, task);
      absl::StatusOr<sim::PickPlaceJudgement> j = sim::JudgePickPlace(scenario, task, result);
      ASSERT_TRUE(j.ok()) << j.status();
      EXPECT_TRUE(j->grasp_on_target) << scenario.scene.LabelName(j->grasp_label);
      ASSERT_FALSE(j->places.empty()) << result.task().pick_place().empty_reason();
      for (const sim::PlaceJudgement& p : j->places) {
        EXPECT_TRUE(p.inside) << p.detail;
        EXPECT_TRUE(p.collision_free) << p.detail;
      }
    }
  }
  EXPECT_GE(tasks, 3);
}

// A placement counts only with the named object in the hand: the tennis ball carried onto the
// crate's cushion, clear of everything, is no placed mug.
TEST(TaskJudgeTest, PlacingAnObjectOtherThanTheNamedOneFails) {
  const sim::Scenario scenario = sim::LoadBuiltinScenario("place_mug_crate").value();
  const sim::Task& task = scenario.tasks.front();
  const auto pose = [](double x, double y, double z) {
    v1::RigidTransform t;
    t.mutable_translation()->set_x(x);
    t.mutable_translation()->set_y(y);
    t.mutable_translation()->set_z(z);
    t.mutable_rotation()->set_w(1);
    return t;
  };
  v1::GroundingResult result;
  *result.add_grasps()->mutable_x_wg() = pose(0.36, -0.15, 0.032);  // the ball's centre
  v1::PickPlaceResult* plan = result.mutable_task()->mutable_pick_place();
  plan->set_grasp_index(0);
  v1::PlaceCandidate* place = plan->add_places();
  place->mutable_spot_w()->set_x(0.694);  // the cushion's top centre
  place->mutable_spot_w()->set_y(-0.03);
  place->mutable_spot_w()->set_z(0.018);
  *place->mutable_x_wg() = pose(0.694, -0.03, 0.06);  // the ball 1 cm above the cushion
  const sim::PickPlaceJudgement ball = sim::JudgePickPlace(scenario, task, result).value();
  EXPECT_EQ(scenario.scene.LabelName(ball.grasp_label), "tennis_ball/ball");
  EXPECT_FALSE(ball.holds_named_object);
  ASSERT_EQ(ball.places.size(), 1u);
  EXPECT_TRUE(ball.places[0].inside) << ball.places[0].detail;
  EXPECT_TRUE(ball.places[0].collision_free) << ball.places[0].detail;
  EXPECT_FALSE(ball.places[0].success);
  EXPECT_TRUE(absl::StrContains(ball.places[0].detail, "holding tennis_ball, not the named"));

  // The same motion from the mug's handle holds the named object.
  *result.mutable_grasps(0)->mutable_x_wg() = pose(0.38, 0.14, 0.05);
  const sim::PickPlaceJudgement mug = sim::JudgePickPlace(scenario, task, result).value();
  EXPECT_EQ(
      scenario.scene.PartOfLabel(mug.grasp_label).object_index,
      scenario.scene.PartOfLabel(scenario.scene.LabelOf("red_mug/handle").value()).object_index);
  EXPECT_TRUE(mug.holds_named_object);
}

// Bad task input is refused at the edge, before a frame is taken, naming the field and value.
TEST_F(TasksTest, BadTasksAreInvalidArgumentNamingTheField) {
  const sim::Scenario& scenario = library_->front();
  auto refused = [&](const v1::SessionConfig& config) {
    const testing::GroundRun run = testing::RunGround(stack_->stub(), config, {});
    EXPECT_EQ(run.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    return run.status.error_message();
  };
  v1::SessionConfig config = testing::SimConfig(scenario, {"the handle", "the blade"}, *camera_);
  config.mutable_task()->mutable_handover();
  EXPECT_TRUE(absl::StrContains(refused(config), "config.task.handover.human_p_W: required"));
  v1::Vec3* human = config.mutable_task()->mutable_handover()->mutable_human_p_w();
  human->set_x(std::nan(""));
  EXPECT_TRUE(absl::StrContains(refused(config), "config.task.handover.human_p_W: (nan, 0, 0)"));
  human->set_x(40);
  EXPECT_TRUE(absl::StrContains(refused(config), "config.task.handover.human_p_W: (40, 0, 0)"));
  human->set_x(1);
  config.mutable_task()->mutable_handover()->set_lift_m(-1);
  EXPECT_TRUE(absl::StrContains(refused(config), "config.task.handover.lift_m: -1"));
  config = testing::SimConfig(scenario, {"the mug"}, *camera_);
  config.mutable_task()->mutable_pick_place();
  EXPECT_TRUE(absl::StrContains(refused(config), "config.task: a pick and place needs 2 prompts"));
}

}  // namespace
}  // namespace p2a::server
