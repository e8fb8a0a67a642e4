// Attacks on p2a-server's sessions, replayed on loopback: a remote crash through an AddPrompt
// that no MLLM call answered, MLLM text that is not UTF-8 (once it made every client hang),
// streams that send nothing and hold running places, and one robot taking every running place.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_format.h"
#include "common/geometry/scan_planner.h"
#include "common/net/access.h"
#include "common/util/utf8.h"
#include "server/pipeline/session_memory.h"
#include "server/testing/loopback_stack.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;
using testing::GroundRun;
using testing::RunGround;

constexpr char kScene[] = "office_supplies";

class ServerAttacksTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scenario_ = new sim::Scenario(sim::LoadBuiltinScenario(kScene).value());
    camera_ = new PinholeCamera(D435iColorCamera(160, 90).value());
    frames_ = new std::vector<v1::Frame>(testing::ScanFrames(*scenario_, *camera_, 3));
  }
  static void TearDownTestSuite() {
    delete frames_;
    delete camera_;
    delete scenario_;
  }

  v1::SessionConfig Config(const std::vector<std::string>& prompts) const {
    v1::SessionConfig config = testing::SimConfig(*scenario_, prompts, *camera_);
    config.mutable_options()->set_voxel_size_m(0.008);
    return config;
  }
  std::string Prompt(int i) const { return scenario_->prompts[i].text; }

  static sim::Scenario* scenario_;
  static PinholeCamera* camera_;
  static std::vector<v1::Frame>* frames_;
};

sim::Scenario* ServerAttacksTest::scenario_ = nullptr;
PinholeCamera* ServerAttacksTest::camera_ = nullptr;
std::vector<v1::Frame>* ServerAttacksTest::frames_ = nullptr;

absl::StatusOr<v1::AddPromptResponse> AddPrompt(v1::Grounding::Stub& stub, const std::string& id,
                                                const std::string& prompt) {
  v1::AddPromptRequest request;
  request.set_session_id(id);
  request.set_prompt(prompt);
  v1::AddPromptResponse response;
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  const grpc::Status status = stub.AddPrompt(&context, request, &response);
  if (!status.ok()) {
    return absl::Status(static_cast<absl::StatusCode>(status.error_code()), status.error_message());
  }
  return response;
}

// The crash: the unanswered prompt stayed in the session but not in its result, and the next
// AddPrompt read past the result's prompts.
TEST_F(ServerAttacksTest, AnAddPromptNoMllmCallAnsweredLeavesTheServerUpAndTheIndicesRight) {
  testing::LoopbackOptions options;
  options.oracle.latency_s = 0.01;
  options.server.store.session_ttl = absl::Seconds(60);
  auto stack = testing::LoopbackStack::Start(std::move(options)).value();
  const GroundRun first = RunGround(stack->stub(), Config({Prompt(0)}), *frames_);
  ASSERT_TRUE(first.status.ok()) << first.status.error_message();

  // The oracle's scene holds no such prompt: every MLLM call fails.
  const absl::StatusOr<v1::AddPromptResponse> unanswered =
      AddPrompt(stack->stub(), first.session_id(), "the purple elephant's left ear");
  EXPECT_FALSE(unanswered.ok());
  const absl::StatusOr<v1::AddPromptResponse> answered =
      AddPrompt(stack->stub(), first.session_id(), Prompt(1));
  ASSERT_TRUE(answered.ok()) << answered.status();
  EXPECT_EQ(answered->prompt_index(), 2);
  const v1::GroundingResult& result = answered->result();
  ASSERT_EQ(result.prompts_size(), 3);
  for (int p = 0; p < 3; ++p) EXPECT_EQ(result.prompts(p).prompt_index(), p);
  EXPECT_EQ(result.prompts(1).prompt(), "the purple elephant's left ear");
  EXPECT_EQ(result.prompts(1).modes_size(), 0);
  EXPECT_EQ(result.prompts(1).grasp_indices_size(), 0);
  EXPECT_TRUE(absl::StartsWith(result.prompts(1).no_grasp_reason(), "no answer: "))
      << result.prompts(1).no_grasp_reason();
  EXPECT_EQ(result.prompts(2).prompt(), Prompt(1));
  EXPECT_GT(result.prompts(2).modes_size(), 0);
  for (int g : result.prompts(2).grasp_indices()) EXPECT_LT(g, result.grasps_size());

  // The server still serves: the stored result is the same.
  v1::GetResultRequest get;
  get.set_session_id(first.session_id());
  v1::GroundingResult stored;
  grpc::ClientContext context;
  ASSERT_TRUE(stack->stub().GetResult(&context, get, &stored).ok());
  EXPECT_EQ(stored.prompts_size(), 3);
}

// An MLLM host's 502 page in Latin-1, quoted into the errors and the raw text.
// Every other question fails with it.
class Latin1Pointing final : public PointingClient {
 public:
  void Ask(PointingQuestion question, PointingCallback done) override {
    if (asked_++ % 2 == 1) {
      done(
          absl::UnavailableError("MLLM host: HTTP 502: <html>Passerelle d\xE9"
                                 "faillante</html>"));
      return;
    }
    PointingAnswer answer;
    answer.points = {{0.5, 0.5}};
    answer.raw_text = "<point x=\"50\" y=\"50\">caf\xE9</point>";
    done(answer);
  }

 private:
  std::atomic<int> asked_{0};
};

TEST_F(ServerAttacksTest, TextFromTheMllmThatIsNotUtf8ReachesTheClientAsValidUtf8) {
  GroundingServerOptions options;
  options.listen = "127.0.0.1:0";
  auto server = GroundingServer::Start(options, std::make_unique<Latin1Pointing>(), nullptr);
  ASSERT_TRUE(server.ok()) << server.status();
  auto channel = grpc::CreateChannel(absl::StrFormat("127.0.0.1:%d", (*server)->port()),
                                     grpc::InsecureChannelCredentials());
  auto stub = v1::Grounding::NewStub(channel);
  const GroundRun run = RunGround(*stub, Config({"answered"}), *frames_, {.deadline_s = 60});
  // Before: the client could not parse the error event and the call never ended.
  EXPECT_NE(run.status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED)
      << run.status.error_message();
  int errors = 0, points = 0;
  for (const v1::GroundEvent& e : run.events) {
    if (e.has_error()) {
      ++errors;
      EXPECT_EQ(FirstInvalidUtf8(e.error().message()), std::nullopt);
      EXPECT_TRUE(absl::StrContains(e.error().message(),
                                    "Passerelle d\xEF\xBF\xBD"
                                    "faillante"))
          << e.error().message();
    }
    if (e.has_points()) {
      ++points;
      EXPECT_EQ(FirstInvalidUtf8(e.points().raw_text()), std::nullopt);
    }
  }
  EXPECT_GT(errors, 0);
  EXPECT_GT(points, 0);
}

TEST_F(ServerAttacksTest, StreamsThatSendNothingAreEndedAndFreeTheirRunningPlaces) {
  GroundingServerOptions options;
  options.listen = "127.0.0.1:0";
  options.stream_idle_timeout = absl::Milliseconds(500);
  options.scheduling.max_running_sessions = 1;
  auto server = GroundingServer::Start(options, std::make_unique<Latin1Pointing>(), nullptr);
  ASSERT_TRUE(server.ok()) << server.status();
  auto stub = v1::Grounding::NewStub(grpc::CreateChannel(
      absl::StrFormat("127.0.0.1:%d", (*server)->port()), grpc::InsecureChannelCredentials()));

  const auto start = std::chrono::steady_clock::now();
  // A config, then nothing: it holds the only running place until the idle timeout.
  const GroundRun idle =
      RunGround(*stub, Config({"answered"}), {}, {.send_end = false, .deadline_s = 20});
  const double idle_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(idle.status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED)
      << idle.status.error_message();
  EXPECT_TRUE(absl::StrContains(idle.status.error_message(), "stream_idle_timeout"))
      << idle.status.error_message();
  EXPECT_LT(idle_s, 5);  // the server's 0.5 s, not the client's 20 s
  // Its place is free again: a whole session runs.
  const GroundRun next = RunGround(*stub, Config({"answered"}), *frames_, {.deadline_s = 60});
  EXPECT_TRUE(next.status.ok()) << next.status.error_message();

  // A stream that never sends its config is ended as well.
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  auto stream = stub->Ground(&context);
  v1::GroundEvent event;
  while (stream->Read(&event)) {
  }
  const grpc::Status silent = stream->Finish();
  EXPECT_EQ(silent.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << silent.error_message();
}

TEST_F(ServerAttacksTest, OneRobotCannotTakeEveryRunningPlace) {
  constexpr char kGreedy[] = "greedy-robot-token-0123456789";
  constexpr char kHonest[] = "honest-robot-token-9876543210";
  GroundingServerOptions options;
  options.listen = "127.0.0.1:0";
  options.scheduling.max_running_sessions = 4;
  options.tokens = std::make_shared<const net::TokenTable>(
      net::TokenTable::Parse(absl::StrFormat("greedy %s\nhonest %s\n", kGreedy, kHonest), "t")
          .value());
  auto server = GroundingServer::Start(options, std::make_unique<Latin1Pointing>(), nullptr);
  ASSERT_TRUE(server.ok()) << server.status();
  const std::string target = absl::StrFormat("127.0.0.1:%d", (*server)->port());
  auto greedy = v1::Grounding::NewStub(net::MakeChannel(target, {"", "", kGreedy}).value());
  auto honest = v1::Grounding::NewStub(net::MakeChannel(target, {"", "", kHonest}).value());

  // The greedy robot opens streams that hold their sessions (a config, then nothing).
  std::vector<std::unique_ptr<grpc::ClientContext>> contexts;
  std::vector<std::unique_ptr<grpc::ClientReaderWriter<v1::GroundRequest, v1::GroundEvent>>>
      streams;
  int admitted = 0;
  grpc::Status refused;
  for (int i = 0; i < 4; ++i) {
    contexts.push_back(std::make_unique<grpc::ClientContext>());
    contexts.back()->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    streams.push_back(greedy->Ground(contexts.back().get()));
    v1::GroundRequest request;
    *request.mutable_config() = Config({"answered"});
    ASSERT_TRUE(streams.back()->Write(request));
    v1::GroundEvent event;
    if (streams.back()->Read(&event) && event.has_started()) {
      ++admitted;
    } else {
      refused = streams.back()->Finish();
      streams.pop_back();
    }
  }
  EXPECT_EQ(admitted, 2);  // the default max_running_sessions_per_robot
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_TRUE(absl::StrContains(refused.error_message(), "max_running_sessions_per_robot"))
      << refused.error_message();
  // The other robot still runs its session.
  const GroundRun run = RunGround(*honest, Config({"answered"}), *frames_, {.deadline_s = 60});
  EXPECT_TRUE(run.status.ok()) << run.status.error_message();
  for (auto& context : contexts) context->TryCancel();
  for (auto& stream : streams) stream->Finish();
}

// Finished sessions kept their fields outside the memory budget: sixteen of them could hold
// many times the budget.
TEST_F(ServerAttacksTest, KeptSessionsCountInTheBudgetAndTheOldestLetsGoOfItsFieldFirst) {
  const v1::SessionConfig config = Config({Prompt(0)});
  GroundingServerOptions options;
  options.listen = "127.0.0.1:0";
  options.store.session_ttl = absl::Seconds(60);
  const SessionMemory one =
      EstimateSessionMemory(SettingsFromConfig(config, options.limits).value(), options.limits);
  const int64_t one_bytes = one.field_bytes + one.host_bytes;
  options.scheduling.host_memory_budget_bytes = one_bytes * 5 / 2;  // two sessions fit, not three
  auto server = GroundingServer::Start(options, std::make_unique<Latin1Pointing>(), nullptr);
  ASSERT_TRUE(server.ok()) << server.status();
  auto stub = v1::Grounding::NewStub(grpc::CreateChannel(
      absl::StrFormat("127.0.0.1:%d", (*server)->port()), grpc::InsecureChannelCredentials()));
  auto kept_bytes = [&] { return (*server)->scheduler().Load()[0].memory_bytes; };

  std::vector<std::string> ids;
  for (int i = 0; i < 4; ++i) {
    const GroundRun run = RunGround(*stub, config, *frames_, {.deadline_s = 60});
    ASSERT_TRUE(run.result().has_value()) << i << ": " << run.status.error_message();
    ids.push_back(run.session_id());
    // Done sessions keep their fields, and the budget counts them: never more than two.
    EXPECT_EQ(kept_bytes(), std::min(i + 1, 2) * one_bytes) << i;
    EXPECT_LE(kept_bytes(), options.scheduling.host_memory_budget_bytes);
  }
  // The two oldest let go of their fields; their results stay.
  for (int i = 0; i < 4; ++i) {
    v1::GetResultRequest get;
    get.set_session_id(ids[i]);
    v1::GroundingResult result;
    grpc::ClientContext context;
    EXPECT_TRUE(stub->GetResult(&context, get, &result).ok()) << i;
    const absl::StatusOr<v1::AddPromptResponse> added = AddPrompt(*stub, ids[i], "answered");
    if (i < 2) {
      EXPECT_EQ(added.status().code(), absl::StatusCode::kFailedPrecondition) << added.status();
      EXPECT_TRUE(absl::StrContains(added.status().message(), "let go of its field"))
          << added.status();
    } else {
      EXPECT_TRUE(added.ok()) << i << ": " << added.status();
    }
  }
}

// Found with the Ground stream fuzzer's seeds: every RGB-D voxel above the TSDF band's 8 mm
// (the API allows up to 5 cm) failed after SessionStarted, and a field that could not be made
// could fail the session before its SessionStarted was sent.
TEST_F(ServerAttacksTest, ACoarseVoxelSessionGroundsAndEverySessionStartsFirst) {
  GroundingServerOptions options;
  options.listen = "127.0.0.1:0";
  auto server = GroundingServer::Start(options, std::make_unique<Latin1Pointing>(), nullptr);
  ASSERT_TRUE(server.ok()) << server.status();
  auto stub = v1::Grounding::NewStub(grpc::CreateChannel(
      absl::StrFormat("127.0.0.1:%d", (*server)->port()), grpc::InsecureChannelCredentials()));
  v1::SessionConfig config = Config({"answered"});
  config.mutable_options()->set_voxel_size_m(0.02);
  const GroundRun run = RunGround(*stub, config, *frames_, {.deadline_s = 60});
  EXPECT_TRUE(run.result().has_value()) << run.status.error_message();
  ASSERT_FALSE(run.events.empty());
  EXPECT_TRUE(run.events.front().has_started());
}

}  // namespace
}  // namespace p2a::server
