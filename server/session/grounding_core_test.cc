// The grounding core without gRPC: a session started, streamed and read back through it; the
// calls that name a session keep robots apart; cancel and drain end sessions with their codes.
#include "server/session/grounding_core.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "absl/synchronization/mutex.h"
#include "common/geometry/scan_planner.h"
#include "server/testing/loopback_stack.h"
#include "sim/renderer.h"
#include "sim/scenario.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;
using ::testing::HasSubstr;

// Points at the image's centre at once.
class CentrePointing final : public PointingClient {
 public:
  void Ask(PointingQuestion question, PointingCallback done) override {
    PointingAnswer answer;
    answer.points = {{0.5, 0.5}};
    done(std::move(answer));
  }
};

// Holds every question: the sessions stay running.
class SilentPointing final : public PointingClient {
 public:
  void Ask(PointingQuestion question, PointingCallback done) override {}
};

class GroundingCoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scenario_ = sim::LoadBuiltinScenario("office_supplies").value();
    camera_ = D435iColorCamera(160, 90).value();
    ScanOptions scan = ScanOptionsForWorkspace(scenario_.scene.workspace_W().min(),
                                               scenario_.scene.workspace_W().max());
    scan.num_views = 2;
    const std::vector<CameraPose> poses = PlanScan(scan).value();
    for (const CameraPose& pose : poses) {
      const sim::RenderedView view = sim::Render(scenario_.scene, camera_, pose).value();
      frames_.push_back(testing::FrameToProto({"", view.color, view.depth, camera_, pose, 0},
                                              static_cast<int>(frames_.size())));
    }
  }

  std::unique_ptr<GroundingCore> Core(std::unique_ptr<PointingClient> pointing) {
    GroundingCoreOptions options;
    options.store.max_sessions = 4;
    return GroundingCore::Create(options, std::move(pointing), nullptr).value();
  }
  v1::SessionConfig Config(const std::string& id = "") const {
    v1::SessionConfig config = testing::SimConfig(scenario_, {scenario_.prompts[0].text}, camera_);
    config.mutable_options()->set_voxel_size_m(0.006);
    config.set_session_id(id);
    return config;
  }

  sim::Scenario scenario_;
  PinholeCamera camera_;
  std::vector<v1::Frame> frames_;
};

TEST_F(GroundingCoreTest, ASessionStartedThroughTheCoreIsReadBackByItsRobotOnly) {
  std::unique_ptr<GroundingCore> core = Core(std::make_unique<CentrePointing>());
  absl::StatusOr<std::shared_ptr<SessionPipeline>> session =
      core->StartSession("robot-a", Config("scan-1"));
  ASSERT_TRUE(session.ok()) << session.status();
  absl::Mutex mu;
  bool ended = false;
  std::vector<std::string> errors;
  (*session)->Start(
      [&](const v1::GroundEvent& event) {
        core->Observe(event);
        absl::MutexLock lock(&mu);
        if (event.has_error()) errors.push_back(event.error().message());
        ended = ended || event.has_result() || (event.has_error() && event.error().fatal());
      },
      absl::InfiniteFuture());
  for (const v1::Frame& frame : frames_) (*session)->AddFrame(frame);
  (*session)->EndCapture();
  {
    absl::MutexLock lock(&mu);
    mu.Await(absl::Condition(&ended));
  }
  (*session)->DetachSink();
  EXPECT_THAT(errors, ::testing::IsEmpty());

  const absl::StatusOr<v1::GroundingResult> result = core->Result("robot-a", "scan-1");
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->state(), v1::SESSION_STATE_DONE);
  EXPECT_EQ(result->frames_used(), 2);
  EXPECT_EQ(core->Result("robot-b", "scan-1").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(core->Get("robot-a", "no such id!").status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(core->List("robot-a").size(), 1u);
  EXPECT_TRUE(core->List("robot-b").empty());
  EXPECT_THAT(core->RenderMetrics(), HasSubstr("p2a_sessions_started_total 1"));
}

TEST_F(GroundingCoreTest, ABadConfigIsRefusedNamingItsField) {
  std::unique_ptr<GroundingCore> core = Core(std::make_unique<CentrePointing>());
  v1::SessionConfig config = Config();
  config.clear_prompts();
  const absl::StatusOr<std::shared_ptr<SessionPipeline>> session = core->StartSession("", config);
  EXPECT_EQ(session.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(session.status().message(), HasSubstr("config.prompts"));
  EXPECT_TRUE(core->List("").empty());
}

TEST_F(GroundingCoreTest, CancelEndsARunningSessionAndDropsIt) {
  std::unique_ptr<GroundingCore> core = Core(std::make_unique<SilentPointing>());
  std::shared_ptr<SessionPipeline> session = core->StartSession("", Config("scan-2")).value();
  session->Start([](const v1::GroundEvent&) {}, absl::InfiniteFuture());
  const absl::StatusOr<v1::SessionState> before = core->Cancel("", "scan-2");
  ASSERT_TRUE(before.ok()) << before.status();
  EXPECT_EQ(*before, v1::SESSION_STATE_CAPTURING);
  EXPECT_EQ(session->state(), v1::SESSION_STATE_CANCELLED);
  EXPECT_EQ(core->Get("", "scan-2").status().code(), absl::StatusCode::kNotFound);
  session->DetachSink();
}

TEST_F(GroundingCoreTest, DrainEndsWhatStillRunsAndRefusesNewSessions) {
  std::unique_ptr<GroundingCore> core = Core(std::make_unique<SilentPointing>());
  std::shared_ptr<SessionPipeline> session = core->StartSession("", Config()).value();
  session->Start([](const v1::GroundEvent&) {}, absl::InfiniteFuture());
  core->Drain(absl::Milliseconds(50));
  EXPECT_TRUE(core->draining());
  EXPECT_EQ(session->state(), v1::SESSION_STATE_FAILED);
  EXPECT_THAT(session->Result().status().message(), HasSubstr("the server is shutting down"));
  EXPECT_EQ(core->StartSession("", Config()).status().code(), absl::StatusCode::kUnavailable);
  session->DetachSink();
}

}  // namespace
}  // namespace p2a::server
