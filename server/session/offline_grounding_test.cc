// GroundOffline: a simulated scan and the oracle's answers through the server's pipeline
// in-process, the answer on the prompt's part, the paper's method set on the session; its input
// checks name the field.
#include "server/session/offline_grounding.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/geometry/scan_planner.h"
#include "server/pipeline/generator_grasp_planner.h"
#include "server/testing/loopback_stack.h"
#include "sim/ground_truth.h"
#include "sim/oracle.h"
#include "sim/renderer.h"
#include "sim/scenario.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;
using ::testing::HasSubstr;

class GroundOfflineTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scenario_ = new sim::Scenario(sim::LoadBuiltinScenario("office_supplies").value());
    const PinholeCamera camera = D435iColorCamera(320, 180).value();
    ScanOptions scan = ScanOptionsForWorkspace(scenario_->scene.workspace_W().min(),
                                               scenario_->scene.workspace_W().max());
    scan.num_views = 6;
    frames_ = new std::vector<PosedFrame>;
    truth_ = new std::vector<sim::ViewGroundTruth>;
    const std::vector<CameraPose> poses = PlanScan(scan).value();
    for (const CameraPose& pose : poses) {
      const sim::RenderedView view = sim::Render(scenario_->scene, camera, pose).value();
      frames_->push_back({"", view.color, view.depth, camera, pose, 0});
      truth_->push_back(sim::ViewGroundTruth::Compute(scenario_->scene, camera, pose).value());
    }
  }
  static void TearDownTestSuite() {
    delete truth_;
    delete frames_;
    delete scenario_;
  }

  // A session of the scenario's first prompt on the rendered frames.
  static OfflineSession Session() {
    OfflineSession session;
    session.settings =
        SettingsFromConfig(
            testing::SimConfig(*scenario_, {scenario_->prompts[0].text}, frames_->front().camera),
            session.limits)
            .value();
    session.frames = *frames_;
    return session;
  }

  // The answers of an oracle that never errs, for the scenario's first prompt.
  static RecordedAnswers PerfectAnswers() {
    sim::OracleOptions options;
    options.confusion_probability = 0;
    options.hidden_confuser_probability = 0;
    const sim::Oracle oracle(scenario_->scene, options);
    RecordedAnswers answers(1);
    for (const sim::ViewGroundTruth& view : *truth_) {
      answers[0].push_back(oracle.Answer(scenario_->prompts[0], view).points);
    }
    return answers;
  }

  static sim::Scenario* scenario_;
  static std::vector<PosedFrame>* frames_;
  static std::vector<sim::ViewGroundTruth>* truth_;
};

sim::Scenario* GroundOfflineTest::scenario_ = nullptr;
std::vector<PosedFrame>* GroundOfflineTest::frames_ = nullptr;
std::vector<sim::ViewGroundTruth>* GroundOfflineTest::truth_ = nullptr;

TEST_F(GroundOfflineTest, AnOracleThatNeverErrsGroundsThePromptOnItsPart) {
  const sim::Prompt& prompt = scenario_->prompts[0];
  const RecordedAnswers answers = PerfectAnswers();
  OfflineSession session = Session();
  session.answers = &answers;
  const absl::StatusOr<OfflineGrounding> grounded = GroundOffline(session);
  ASSERT_TRUE(grounded.ok()) << grounded.status();
  EXPECT_EQ(grounded->result.state(), v1::SESSION_STATE_DONE);
  EXPECT_EQ(grounded->result.frames_used(), static_cast<int>(frames_->size()));
  ASSERT_EQ(grounded->result.prompts_size(), 1);
  ASSERT_GT(grounded->result.prompts(0).modes_size(), 0);
  const v1::Vec3& p = grounded->result.prompts(0).modes(0).p_w();
  double distance = INFINITY;
  for (int label : prompt.target_labels) {
    distance = std::min(distance, sim::DistanceToPart(scenario_->scene, label,
                                                      Eigen::Vector3d(p.x(), p.y(), p.z())));
  }
  EXPECT_LT(distance, 0.01) << prompt.text;
  ASSERT_TRUE(grounded->cloud.has_value());
  EXPECT_GT(grounded->cloud->size(), 1000u);
  EXPECT_TRUE(grounded->cloud->channels.contains("relevancy_0"));
}

// The paper's method set on the session, as a benchmark sets it: the answer is the cloud's point
// of highest raw relevancy, and the generator's grasps rank by their raw relevancy alone (ties by
// quality), none first for holding the answer.
TEST_F(GroundOfflineTest, ThePapersMethodAnswersWithTheRawArgmaxAndRanksByRawRelevancy) {
  const RecordedAnswers answers = PerfectAnswers();
  const std::unique_ptr<GraspPlanner> planner = MakeGeneratorGraspPlanner();
  OfflineSession session = Session();
  session.settings.method = GroundingMethod::Paper();
  session.answers = &answers;
  session.grasps = planner.get();
  const absl::StatusOr<OfflineGrounding> grounded = GroundOffline(session);
  ASSERT_TRUE(grounded.ok()) << grounded.status();
  ASSERT_TRUE(grounded->cloud.has_value());
  const std::vector<float>& relevancy = grounded->cloud->channels.at("relevancy_0");
  const size_t argmax = std::max_element(relevancy.begin(), relevancy.end()) - relevancy.begin();
  const v1::PromptResult& prompt = grounded->result.prompts(0);
  ASSERT_GT(prompt.modes_size(), 0);
  const Eigen::Vector3f argmax_W = grounded->cloud->points[argmax];
  for (const v1::Vec3& p : {prompt.modes(0).p_w(), prompt.modes(0).surface_p_w()}) {
    EXPECT_EQ(Eigen::Vector3f(p.x(), p.y(), p.z()), argmax_W);
  }
  EXPECT_FLOAT_EQ(prompt.modes(0).relevancy(), relevancy[argmax]);
  ASSERT_GT(prompt.grasp_indices_size(), 1) << prompt.no_grasp_reason();
  for (int i = 0; i < prompt.grasp_indices_size(); ++i) {
    const v1::Grasp& g = grounded->result.grasps(prompt.grasp_indices(i));
    EXPECT_FALSE(g.holds_answer()) << i;
    if (i == 0) continue;
    const v1::Grasp& before = grounded->result.grasps(prompt.grasp_indices(i - 1));
    EXPECT_TRUE(before.relevancy() > g.relevancy() ||
                (before.relevancy() == g.relevancy() && before.quality() >= g.quality()))
        << i;
  }
}

TEST_F(GroundOfflineTest, AnswersOfTheWrongShapeNameTheField) {
  OfflineSession session = Session();
  RecordedAnswers two_prompts(2, std::vector<std::vector<Eigen::Vector2d>>(frames_->size()));
  session.answers = &two_prompts;
  absl::StatusOr<OfflineGrounding> grounded = GroundOffline(session);
  EXPECT_EQ(grounded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(grounded.status().message(), HasSubstr("answers: 2 prompts"));

  RecordedAnswers short_answers(1, std::vector<std::vector<Eigen::Vector2d>>(2));
  session.answers = &short_answers;
  grounded = GroundOffline(session);
  EXPECT_EQ(grounded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(grounded.status().message(), HasSubstr("answers[0]: 2 frames"));

  session.frames.clear();
  grounded = GroundOffline(session);
  EXPECT_EQ(grounded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(grounded.status().message(), HasSubstr("frames: none"));
}

// A pointing client that fails every question, as an MLLM host that is down.
class DownPointing final : public PointingClient {
 public:
  void Ask(PointingQuestion question, PointingCallback done) override {
    done(absl::UnavailableError("the MLLM host is down"));
  }
};

TEST_F(GroundOfflineTest, ASessionWhoseViewsAllFailEndsWithTheSessionsError) {
  OfflineSession session = Session();
  DownPointing down;
  session.pointing = &down;
  const absl::StatusOr<OfflineGrounding> grounded = GroundOffline(session);
  EXPECT_EQ(grounded.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(grounded.status().message(), HasSubstr("no view got an MLLM answer"));
}

}  // namespace
}  // namespace p2a::server
