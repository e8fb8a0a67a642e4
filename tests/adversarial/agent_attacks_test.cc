// Attacks on the robot agent's service (`p2a-agent --serve`), replayed on loopback: an anonymous
// RunTask that moved the arm, a caller asking for any priority, a cancelled call whose arm went on
// grasping, and a second agent sharing the first one's port.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include "absl/strings/str_format.h"
#include "common/geometry/scan_planner.h"
#include "common/net/access.h"
#include "point2act/v1/agent.grpc.pb.h"
#include "robot_agent/agent.h"
#include "robot_agent/agent_service.h"
#include "robot_agent/arm/sim_arm.h"
#include "robot_agent/camera/sim_camera.h"
#include "robot_agent/executor.h"
#include "server/testing/loopback_stack.h"
#include "sim/scenario.h"

namespace p2a::agent {
namespace {

namespace v1 = point2act::v1;

constexpr char kPrompt[] = "the handle of the red mug";
constexpr char kOperatorToken[] = "operator-token-0123456789";
constexpr char kGuestToken[] = "guest-token-0123456789ab";

std::shared_ptr<const net::TokenTable> Tokens() {
  return std::make_shared<const net::TokenTable>(
      net::TokenTable::Parse(
          absl::StrFormat("operator %s max_priority=2\nguest %s\n", kOperatorToken, kGuestToken),
          "tokens")
          .value());
}

bool Same(const RigidTransform& a, const RigidTransform& b) {
  return (a.matrix() - b.matrix()).norm() < 1e-9;
}

// The simulated arm, recording every command; when the flange reaches the trigger pose it
// cancels the client's call and takes a real arm's time to finish the move, so that the cancel
// has reached the agent before its next step.
class CancellingArm final : public Arm {
 public:
  explicit CancellingArm(SimArm* arm) : arm_(arm) {}

  void CancelAt(const RigidTransform& X_WF, grpc::ClientContext* context) {
    std::lock_guard<std::mutex> lock(mutex_);
    trigger_ = X_WF;
    context_ = context;
  }
  // The commands after the cancel, in order: "open", "grasp", "move".
  std::vector<std::string> after_cancel() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return after_cancel_;
  }
  bool cancelled() const { return cancelled_; }

  absl::StatusOr<RigidTransform> FlangePose() override { return arm_->FlangePose(); }
  absl::Status MoveFlangeTo(const RigidTransform& X_WF) override {
    Record("move");
    absl::Status moved = arm_->MoveFlangeTo(X_WF);
    grpc::ClientContext* context = nullptr;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (context_ != nullptr && Same(X_WF, trigger_)) std::swap(context, context_);
    }
    if (context != nullptr) {
      context->TryCancel();
      std::this_thread::sleep_for(std::chrono::milliseconds(1000));
      cancelled_ = true;
    }
    return moved;
  }
  absl::StatusOr<GripperResult> OpenGripper(double width_m) override {
    Record("open");
    return arm_->OpenGripper(width_m);
  }
  absl::StatusOr<GripperResult> Grasp(double width_m, double speed_mps, double force_n) override {
    Record("grasp");
    return arm_->Grasp(width_m, speed_mps, force_n);
  }
  std::string Describe() const override { return arm_->Describe(); }

 private:
  void Record(const std::string& command) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (cancelled_) after_cancel_.push_back(command);
  }

  SimArm* arm_;
  mutable std::mutex mutex_;
  RigidTransform trigger_;
  grpc::ClientContext* context_ = nullptr;
  std::atomic<bool> cancelled_{false};
  std::vector<std::string> after_cancel_;
};

class AgentAttacksTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<sim::Scenario> scenario = sim::LoadBuiltinScenario("breakfast_table");
    ASSERT_TRUE(scenario.ok()) << scenario.status();
    scenario_ = std::make_unique<sim::Scenario>(*std::move(scenario));
    SimArmOptions arm_options;
    arm_options.time_scale = 0;
    sim_arm_ = std::make_unique<SimArm>(arm_options);
    arm_ = std::make_unique<CancellingArm>(sim_arm_.get());
    intrinsics_ = *D435iColorCamera(640, 360);
    camera_ = std::make_unique<SimCamera>(
        &scenario_->scene, intrinsics_,
        [this]() -> absl::StatusOr<CameraPose> {
          return CameraPose::FromWorldFromCamera(*sim_arm_->FlangePose() * DefaultHandEye());
        },
        sim::DepthNoiseOptions{.enabled = true});
  }

  // An agent grounding on `grounding` (nowhere by default: a refused call must not get there),
  // served with `options` on a free loopback port.
  void Serve(AgentServerOptions options, std::shared_ptr<grpc::Channel> grounding = nullptr) {
    if (grounding == nullptr) {
      grounding = grpc::CreateChannel("127.0.0.1:1", grpc::InsecureChannelCredentials());
    }
    agent_ = std::make_unique<RobotAgent>(camera_.get(), arm_.get(), DefaultHandEye(), grounding);
    defaults_.config = server::testing::SimConfig(*scenario_, {kPrompt}, intrinsics_);
    absl::StatusOr<std::unique_ptr<AgentServer>> server =
        AgentServer::Start("127.0.0.1:0", agent_.get(), defaults_, std::move(options));
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = *std::move(server);
    stub_ = v1::Agent::NewStub(grpc::CreateChannel(absl::StrFormat("127.0.0.1:%d", server_->port()),
                                                   grpc::InsecureChannelCredentials()));
  }

  grpc::Status RunTask(grpc::ClientContext* context, const std::string& token,
                       const v1::TaskRequest& request) {
    if (!token.empty()) context->AddMetadata(net::kAuthorizationKey, net::BearerValue(token));
    if (context->deadline() == std::chrono::system_clock::time_point::max()) {
      context->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
    }
    std::unique_ptr<grpc::ClientReader<v1::TaskEvent>> reader = stub_->RunTask(context, request);
    v1::TaskEvent event;
    while (reader->Read(&event)) {
    }
    return reader->Finish();
  }
  grpc::Status RunTask(const std::string& token, const v1::TaskRequest& request) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    return RunTask(&context, token, request);
  }

  static v1::TaskRequest Request(int priority = 0) {
    v1::TaskRequest request;
    request.add_prompts(kPrompt);
    request.mutable_options()->set_priority(priority);
    return request;
  }

  std::unique_ptr<sim::Scenario> scenario_;
  PinholeCamera intrinsics_;
  std::unique_ptr<SimArm> sim_arm_;
  std::unique_ptr<CancellingArm> arm_;
  std::unique_ptr<SimCamera> camera_;
  std::unique_ptr<RobotAgent> agent_;
  TaskSpec defaults_;
  std::unique_ptr<AgentServer> server_;
  std::unique_ptr<v1::Agent::Stub> stub_;
};

// Attack: an anonymous RunTask scanned and grasped with the robot's own token.
TEST_F(AgentAttacksTest, AnonymousRunTaskIsRefusedWithTokens) {
  AgentServerOptions options;
  options.tokens = Tokens();
  Serve(options);
  for (const std::string& token : {std::string(), std::string("guessed-token-0123456789")}) {
    const grpc::Status status = RunTask(token, Request());
    EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAUTHENTICATED) << status.error_message();
  }
  EXPECT_EQ(sim_arm_->trajectory().size(), 1u) << "the arm moved for an anonymous caller";
}

// Attack: a caller asked for any priority, ahead of every other robot on the grounding server.
TEST_F(AgentAttacksTest, PriorityAboveTheCallersGrantIsRefused) {
  AgentServerOptions options;
  options.tokens = Tokens();
  Serve(options);
  const grpc::Status above = RunTask(kOperatorToken, Request(100));
  EXPECT_EQ(above.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_NE(above.error_message().find("100 is above the 2"), std::string::npos)
      << above.error_message();
  const grpc::Status ungranted = RunTask(kGuestToken, Request(1));
  EXPECT_EQ(ungranted.error_code(), grpc::StatusCode::PERMISSION_DENIED)
      << ungranted.error_message();
  EXPECT_EQ(sim_arm_->trajectory().size(), 1u);
}

// Attack: cancelling RunTask left the arm closing on the object and lifting it.
TEST_F(AgentAttacksTest, CancellingTheCallStopsTheArmOpenAndRetreated) {
  server::testing::LoopbackOptions stack_options;
  stack_options.oracle.latency_s = 0.01;
  absl::StatusOr<std::unique_ptr<server::testing::LoopbackStack>> stack =
      server::testing::LoopbackStack::Start(std::move(stack_options));
  ASSERT_TRUE(stack.ok()) << stack.status();
  AgentServerOptions options;
  options.tokens = Tokens();
  Serve(options, (*stack)->channel());
  grpc::ClientContext context;
  std::optional<GraspTargets> targets;
  agent_->SetExecuteObserver([&](const v1::Grasp& grasp) {
    targets = *GraspTargetsFromProto(grasp);
    arm_->CancelAt(targets->X_WF, &context);  // cancel once the approach has closed in
  });
  const grpc::Status status = RunTask(&context, kOperatorToken, Request());
  EXPECT_EQ(status.error_code(), grpc::StatusCode::CANCELLED) << status.error_message();
  server_->Shutdown();  // waits for the task to end
  ASSERT_TRUE(targets.has_value()) << "the task never reached its grasp";
  ASSERT_TRUE(arm_->cancelled());
  EXPECT_EQ(arm_->after_cancel(), (std::vector<std::string>{"open", "move"}))
      << "only the safe stop may move the arm after the cancel";
  EXPECT_DOUBLE_EQ(sim_arm_->gripper_width_m(), 0.08);
  EXPECT_TRUE(Same(*sim_arm_->FlangePose(), targets->X_WF_pregrasp));
}

// Attack: a second agent on the same port shared the first one's calls (SO_REUSEPORT).
TEST_F(AgentAttacksTest, ASecondListenerOnThePortIsRefused) {
  Serve({});
  const std::string address = absl::StrFormat("127.0.0.1:%d", server_->port());
  absl::StatusOr<std::unique_ptr<AgentServer>> second =
      AgentServer::Start(address, agent_.get(), defaults_);
  EXPECT_FALSE(second.ok());
  EXPECT_NE(second.status().message().find(address), std::string::npos) << second.status();
}

// Attack: the anonymous service listened on every interface.
TEST_F(AgentAttacksTest, AnonymousServiceOnANonLoopbackAddressIsRefused) {
  Serve({});
  absl::StatusOr<std::unique_ptr<AgentServer>> open =
      AgentServer::Start("0.0.0.0:0", agent_.get(), defaults_);
  EXPECT_EQ(open.status().code(), absl::StatusCode::kInvalidArgument) << open.status();
  EXPECT_NE(open.status().message().find("0.0.0.0:0"), std::string::npos) << open.status();
}

}  // namespace
}  // namespace p2a::agent
