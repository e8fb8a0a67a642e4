// Faults on loopback, through the real gRPC stream: a pointing proxy that restarts
// in the middle of a session, a server that drains for a shutdown, a client that disconnects,
// sessions kept on disk over a server's restart, and two servers behind one client channel
// (round_robin with health checking; follow-up calls to the server that holds the session).
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <future>
#include <map>
#include <opencv2/core.hpp>
#include <random>
#include <set>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/str_format.h"
#include "client/lib/grounding_client.h"
#include "client/lib/server_target.h"
#include "common/geometry/scan_planner.h"
#include "common/io/image_codec.h"
#include "server/service/grounding_server.h"
#include "server/service/server_config.h"
#include "server/testing/loopback_stack.h"

namespace p2a::server {
namespace {

namespace fs = std::filesystem;
namespace v1 = point2act::v1;
using testing::GroundRun;
using testing::RunGround;
using Stream = grpc::ClientReaderWriter<v1::GroundRequest, v1::GroundEvent>;

constexpr char kScene[] = "office_supplies";

// grpc.health.v1.Health/Check of the whole server through raw bytes (Debian ships no health
// stubs): 1 SERVING, 2 NOT_SERVING, -1 when the call fails.
int HealthStatus(const std::shared_ptr<grpc::Channel>& channel) {
  grpc::GenericStub generic(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
  grpc::Slice empty("");  // a ByteBuffer without a slice is not a message
  grpc::ByteBuffer request(&empty, 1), reply;
  std::promise<grpc::Status> done;
  generic.UnaryCall(&context, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request, &reply,
                    [&done](grpc::Status s) { done.set_value(s); });
  if (!done.get_future().get().ok()) return -1;
  std::vector<grpc::Slice> slices;
  if (!reply.Dump(&slices).ok() || slices.size() != 1 || slices[0].size() != 2) return -1;
  return slices[0].begin()[1];
}

// Polls `ready` every 20 ms for up to 10 s.
bool Eventually(const std::function<bool()>& ready) {
  for (int i = 0; i < 500; ++i) {
    if (ready()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

std::shared_ptr<grpc::Channel> Direct(int port) {
  return grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                             grpc::InsecureChannelCredentials());
}

class FaultsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scenario_ = new sim::Scenario(sim::LoadBuiltinScenario(kScene).value());
    camera_ = new PinholeCamera(D435iColorCamera(320, 180).value());
    frames_ = new std::vector<v1::Frame>(testing::ScanFrames(*scenario_, *camera_, 4));
  }
  static void TearDownTestSuite() {
    delete frames_;
    delete camera_;
    delete scenario_;
  }

  // An oracle that never errs (answers are a function of the view and the prompt) and no grasp
  // stage: the tests compare relevant points.
  void StartStack(double latency_s = 0.05, absl::Duration drain = absl::Seconds(30)) {
    testing::LoopbackOptions options;
    options.oracle.pixel_noise_px = 0;
    options.oracle.confusion_probability = 0;
    options.oracle.hidden_confuser_probability = 0;
    options.oracle.latency_s = latency_s;
    options.plan_grasps = false;
    options.server.drain_timeout = drain;
    stack_ = testing::LoopbackStack::Start(std::move(options)).value();
  }
  void TearDown() override {
    stack_.reset();
    if (!dir_.empty()) fs::remove_all(dir_);
  }

  GroundingServerOptions ServerOptions() const {
    GroundingServerOptions options;
    options.drain_timeout = absl::Seconds(30);
    return options;
  }
  const fs::path& Dir() {
    if (dir_.empty()) {
      dir_ =
          fs::temp_directory_path() / ("p2a_faults_test_" + std::to_string(std::random_device()()));
    }
    return dir_;
  }

  v1::SessionConfig Config() const {
    v1::SessionConfig config = testing::SimConfig(*scenario_, {Prompt()}, *camera_);
    config.mutable_options()->set_voxel_size_m(0.004);
    return config;
  }
  std::string Prompt() const { return scenario_->prompts[0].text; }

  static void Send(Stream* stream, const v1::Frame& frame) {
    v1::GroundRequest request;
    *request.mutable_frame() = frame;
    ASSERT_TRUE(stream->Write(request));
  }
  static void End(Stream* stream) {
    v1::GroundRequest request;
    request.mutable_end();
    ASSERT_TRUE(stream->Write(request));
    ASSERT_TRUE(stream->WritesDone());
  }
  // Reads events until `until` holds for one (true) or the stream ends (false).
  static bool ReadUntil(Stream* stream, std::vector<v1::GroundEvent>* events,
                        const std::function<bool(const v1::GroundEvent&)>& until) {
    v1::GroundEvent event;
    while (stream->Read(&event)) {
      events->push_back(event);
      if (until(event)) return true;
    }
    return false;
  }
  // A stream with its config sent and SessionStarted read.
  std::unique_ptr<Stream> Open(v1::Grounding::Stub& stub, grpc::ClientContext* context,
                               std::vector<v1::GroundEvent>* events,
                               v1::SessionConfig config) const {
    std::unique_ptr<Stream> stream = stub.Ground(context);
    v1::GroundRequest request;
    *request.mutable_config() = std::move(config);
    EXPECT_TRUE(stream->Write(request));
    EXPECT_TRUE(ReadUntil(stream.get(), events, [](const auto& e) { return e.has_started(); }));
    return stream;
  }

  static sim::Scenario* scenario_;
  static PinholeCamera* camera_;
  static std::vector<v1::Frame>* frames_;
  std::unique_ptr<testing::LoopbackStack> stack_;
  fs::path dir_;
};

sim::Scenario* FaultsTest::scenario_ = nullptr;
PinholeCamera* FaultsTest::camera_ = nullptr;
std::vector<v1::Frame>* FaultsTest::frames_ = nullptr;

// The prompt results of a run, without the timings, which differ from run to run.
std::string Answers(const v1::GroundingResult& result) {
  std::string out;
  for (const v1::PromptResult& p : result.prompts()) out += p.SerializeAsString();
  return out;
}

TEST_F(FaultsTest, AProxyRestartInTheMiddleOfASessionIsSurvived) {
  StartStack();
  const GroundRun baseline = RunGround(stack_->stub(), Config(), *frames_);
  ASSERT_TRUE(baseline.status.ok()) << baseline.status.error_message();

  grpc::ClientContext context;
  std::vector<v1::GroundEvent> events;
  std::unique_ptr<Stream> stream = Open(stack_->stub(), &context, &events, Config());
  Send(stream.get(), (*frames_)[0]);
  Send(stream.get(), (*frames_)[1]);
  int answered = 0;
  ASSERT_TRUE(ReadUntil(stream.get(), &events, [&](const v1::GroundEvent& e) {
    return e.has_points() && ++answered == 2;
  }));
  // The proxy goes away between two frames: frame 2's question finds nobody, and waits (longer
  // than the retries of a call that fails would last).
  stack_->StopProxy();
  Send(stream.get(), (*frames_)[2]);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  ASSERT_TRUE(stack_->RestartProxy().ok());
  Send(stream.get(), (*frames_)[3]);
  End(stream.get());
  ReadUntil(stream.get(), &events, [](const auto&) { return false; });
  const grpc::Status status = stream->Finish();
  ASSERT_TRUE(status.ok()) << status.error_message();

  int points = 0;
  std::optional<v1::GroundingResult> result;
  for (const v1::GroundEvent& e : events) {
    EXPECT_FALSE(e.has_error()) << e.error().message();
    points += e.has_points();
    if (e.has_result()) result = e.result();
  }
  EXPECT_EQ(points, 4) << "every view answered, the one asked while the proxy was down too";
  ASSERT_TRUE(result.has_value());
  EXPECT_EQ(result->frames_used(), 4);
  // The same answers as a session that saw no restart, bit for bit.
  EXPECT_EQ(Answers(*result), Answers(*baseline.result()));
}

TEST_F(FaultsTest, ShutdownDrainsRunningSessionsAndRefusesNewOnes) {
  StartStack(/*latency_s=*/1.0);
  grpc::ClientContext context;
  std::vector<v1::GroundEvent> events;
  std::unique_ptr<Stream> stream = Open(stack_->stub(), &context, &events, Config());
  Send(stream.get(), (*frames_)[0]);
  ASSERT_TRUE(
      ReadUntil(stream.get(), &events, [](const auto& e) { return e.has_frame_accepted(); }));
  EXPECT_EQ(HealthStatus(stack_->channel()), 1);

  std::thread shutdown([&] { stack_->server().Shutdown(); });
  // While it drains: health says NOT_SERVING and a new session is refused with UNAVAILABLE.
  EXPECT_TRUE(Eventually([&] { return HealthStatus(stack_->channel()) == 2; }));
  const GroundRun refused = RunGround(stack_->stub(), Config(), {(*frames_)[0]});
  EXPECT_EQ(refused.status.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_TRUE(absl::StrContains(refused.status.error_message(), "shutting down"))
      << refused.status.error_message();
  EXPECT_TRUE(refused.session_id().empty());
  // The running session goes on to its result.
  for (size_t i = 1; i < frames_->size(); ++i) Send(stream.get(), (*frames_)[i]);
  End(stream.get());
  ReadUntil(stream.get(), &events, [](const auto&) { return false; });
  const grpc::Status status = stream->Finish();
  shutdown.join();
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_TRUE(events.back().has_result());
  EXPECT_EQ(events.back().result().frames_used(), 4);
}

TEST_F(FaultsTest, ASessionStillRunningAtTheDrainTimeoutEndsWithUnavailable) {
  StartStack(/*latency_s=*/0.05, /*drain=*/absl::Milliseconds(300));
  std::future<GroundRun> run = std::async(std::launch::async, [&] {
    return RunGround(stack_->stub(), Config(), {(*frames_)[0]},
                     {.send_end = false, .deadline_s = 60});
  });
  ASSERT_TRUE(Eventually([&] { return stack_->server().sessions().size() == 1; }));
  const auto start = std::chrono::steady_clock::now();
  stack_->server().Shutdown();
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  const GroundRun ended = run.get();
  EXPECT_EQ(ended.status.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_TRUE(absl::StrContains(ended.status.error_message(), "drain timeout"))
      << ended.status.error_message();
  ASSERT_FALSE(ended.events.empty());
  EXPECT_TRUE(ended.events.back().has_error() && ended.events.back().error().fatal());
}

TEST_F(FaultsTest, AClientThatDisconnectsMidStreamFreesItsWholePipeline) {
  // Slow answers: the questions are still at the proxy when the client goes.
  StartStack(/*latency_s=*/1.0);
  grpc::ClientContext context;
  std::vector<v1::GroundEvent> events;
  std::unique_ptr<Stream> stream = Open(stack_->stub(), &context, &events, Config());
  const std::string id = events.front().started().session_id();
  for (const v1::Frame& f : *frames_) Send(stream.get(), f);
  int accepted = 0;
  ASSERT_TRUE(ReadUntil(stream.get(), &events, [&](const v1::GroundEvent& e) {
    return e.has_frame_accepted() && ++accepted == 4;
  }));
  std::weak_ptr<SessionPipeline> pipeline = stack_->server().sessions().Get(id).value();
  context.TryCancel();
  stream->Finish();
  // Out of the store, and nothing (stream, answers on their way, queues) holds the pipeline:
  // its field, frames and threads are gone.
  EXPECT_TRUE(Eventually([&] { return pipeline.expired(); }));
  EXPECT_EQ(stack_->server().sessions().size(), 0u);
  // The answers that come back later land nowhere, and the server serves the next session.
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  const GroundRun next = RunGround(stack_->stub(), Config(), {(*frames_)[0]});
  EXPECT_TRUE(next.status.ok()) << next.status.error_message();
}

TEST_F(FaultsTest, SessionsKeptOnDiskAreListedAndExportedAfterARestart) {
  StartStack();
  GroundingServerOptions options = ServerOptions();
  options.session_dir = Dir().string();
  std::unique_ptr<GroundingServer> first = stack_->StartAnotherServer(options).value();
  auto first_stub = v1::Grounding::NewStub(Direct(first->port()));
  v1::SessionConfig done_config = Config();
  done_config.set_session_id("done-one");
  const GroundRun done = RunGround(*first_stub, done_config, *frames_);
  ASSERT_TRUE(done.status.ok()) << done.status.error_message();

  // A second session is cut off after two accepted frames: the server goes away.
  v1::SessionConfig cut_config = Config();
  cut_config.set_session_id("cut-off");
  std::future<GroundRun> cut = std::async(std::launch::async, [&] {
    return RunGround(*first_stub, cut_config, {(*frames_)[0], (*frames_)[1]},
                     {.send_end = false, .deadline_s = 60});
  });
  // Both frames accepted (so on disk) and both answers written.
  ASSERT_TRUE(Eventually([&] {
    absl::StatusOr<std::shared_ptr<SessionPipeline>> s = first->sessions().Get("cut-off");
    return s.ok() && (*s)->Summary().num_frames() == 2 &&
           fs::exists(Dir() / "cut-off" / "points" / "frame_00001_prompt_0.binpb") &&
           fs::exists(Dir() / "cut-off" / "points" / "frame_00000_prompt_0.binpb");
  }));
  first.reset();
  cut.get();

  std::unique_ptr<GroundingServer> second = stack_->StartAnotherServer(options).value();
  auto stub = v1::Grounding::NewStub(Direct(second->port()));
  grpc::ClientContext list_context;
  v1::ListSessionsResponse listed;
  ASSERT_TRUE(stub->ListSessions(&list_context, {}, &listed).ok());
  std::map<std::string, v1::SessionSummary> by_id;
  for (const v1::SessionSummary& s : listed.sessions()) by_id[s.session_id()] = s;
  ASSERT_EQ(by_id.size(), 2u);
  EXPECT_EQ(by_id["done-one"].state(), v1::SESSION_STATE_DONE);
  EXPECT_TRUE(by_id["done-one"].restored());
  EXPECT_EQ(by_id["done-one"].num_frames(), 4);
  EXPECT_NE(by_id["cut-off"].state(), v1::SESSION_STATE_DONE);
  EXPECT_EQ(by_id["cut-off"].num_frames(), 2);
  EXPECT_EQ(by_id["cut-off"].prompts(0), Prompt());

  grpc::ClientContext get_context;
  v1::GetResultRequest get;
  get.set_session_id("done-one");
  v1::GroundingResult result;
  ASSERT_TRUE(stub->GetResult(&get_context, get, &result).ok());
  EXPECT_EQ(result.SerializeAsString(), done.result()->SerializeAsString());

  // The export of each: its accepted frames' images, bit for bit, and the answers' masks.
  for (const auto& [id, frames] : {std::pair<std::string, int>{"done-one", 4}, {"cut-off", 2}}) {
    grpc::ClientContext context;
    v1::ExportSessionRequest request;
    request.set_session_id(id);
    auto reader = stub->ExportSession(&context, request);
    v1::DatasetFileChunk chunk;
    std::map<std::string, std::string> files;
    while (reader->Read(&chunk)) files[chunk.path()] += chunk.data();
    const grpc::Status status = reader->Finish();
    ASSERT_TRUE(status.ok()) << id << ": " << status.error_message();
    EXPECT_EQ(files.count("transforms.json"), 1u) << id;
    int images = 0;
    for (const auto& [path, bytes] : files) images += absl::StartsWith(path, "images/");
    EXPECT_EQ(images, frames) << id;
    const cv::Mat exported = DecodeColor(files["images/frame_00001.png"]).value();
    EXPECT_EQ(cv::norm(exported, DecodeColor((*frames_)[1].color()).value(), cv::NORM_INF), 0);
    EXPECT_EQ(files.count("masks/frame_00000_prompt0.png"), 1u) << id;
  }
}

TEST_F(FaultsTest, SessionsSpreadOverTwoServersAndFollowUpsReachTheirOwn) {
  StartStack();
  std::unique_ptr<GroundingServer> other = stack_->StartAnotherServer(ServerOptions()).value();
  const std::vector<int> ports = {stack_->server().port(), other->port()};
  const std::string servers = absl::StrFormat("127.0.0.1:%d,127.0.0.1:%d", ports[0], ports[1]);
  std::shared_ptr<grpc::Channel> balanced = client::ConnectToServer(servers, {}).value();
  auto stub = v1::Grounding::NewStub(balanced);
  // Both servers connected and healthy before the first session is opened.
  ASSERT_TRUE(
      balanced->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(5)));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  std::map<std::string, std::string> server_of;  // session id -> its server_address
  for (int i = 0; i < 4; ++i) {
    const GroundRun run = RunGround(*stub, Config(), {(*frames_)[0], (*frames_)[1]});
    ASSERT_TRUE(run.status.ok()) << run.status.error_message();
    server_of[run.session_id()] = run.events.front().started().server_address();
  }
  std::set<std::string> used;
  for (const auto& [id, address] : server_of) used.insert(address);
  EXPECT_EQ(used, (std::set<std::string>{absl::StrFormat("127.0.0.1:%d", ports[0]),
                                         absl::StrFormat("127.0.0.1:%d", ports[1])}));
  EXPECT_GE(stack_->server().sessions().size(), 1u);
  EXPECT_GE(other->sessions().size(), 1u);
  EXPECT_EQ(stack_->server().sessions().size() + other->sessions().size(), 4u);

  // Follow-ups go to the server that holds the session; the other one does not know it.
  for (const auto& [id, address] : server_of) {
    auto own = v1::Grounding::NewStub(client::ConnectToSessionServer(address, servers, {}).value());
    const int elsewhere = address.ends_with(std::to_string(ports[0])) ? ports[1] : ports[0];
    auto wrong = v1::Grounding::NewStub(Direct(elsewhere));
    v1::GetResultRequest get;
    get.set_session_id(id);
    v1::GroundingResult result;
    grpc::ClientContext own_context, wrong_context;
    EXPECT_TRUE(own->GetResult(&own_context, get, &result).ok()) << id;
    EXPECT_EQ(result.session_id(), id);
    EXPECT_EQ(wrong->GetResult(&wrong_context, get, &result).error_code(),
              grpc::StatusCode::NOT_FOUND);
  }

  // The other server drains: it says NOT_SERVING while its own session runs on, and the
  // balanced channel sends every new session to the healthy one.
  grpc::ClientContext held_context;
  std::vector<v1::GroundEvent> held_events;
  auto direct = v1::Grounding::NewStub(Direct(other->port()));
  std::unique_ptr<Stream> held = Open(*direct, &held_context, &held_events, Config());
  Send(held.get(), (*frames_)[0]);
  std::thread drain([&] { other->Shutdown(); });
  ASSERT_TRUE(Eventually([&] { return HealthStatus(Direct(other->port())) == 2; }));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the Watch reaches the client
  for (int i = 0; i < 4; ++i) {
    const GroundRun run = RunGround(*stub, Config(), {(*frames_)[0]});
    ASSERT_TRUE(run.status.ok()) << run.status.error_message();
    EXPECT_EQ(run.events.front().started().server_address(),
              absl::StrFormat("127.0.0.1:%d", ports[0]));
  }
  End(held.get());
  ReadUntil(held.get(), &held_events, [](const auto&) { return false; });
  EXPECT_TRUE(held->Finish().ok());
  drain.join();
  // And once it is down, too.
  for (int i = 0; i < 2; ++i) {
    EXPECT_TRUE(RunGround(*stub, Config(), {(*frames_)[0]}).status.ok());
  }
}

TEST(ServerTargetTest, ListsResolveToOneAddressPerServerAndBadEntriesAreNamed) {
  EXPECT_EQ(client::ServerTarget("gpu1:50051").value(), "gpu1:50051");
  EXPECT_EQ(client::ServerTarget("dns:///grounding.lab:50051").value(),
            "dns:///grounding.lab:50051");
  EXPECT_EQ(client::ServerTarget("127.0.0.1:1, 127.0.0.2:2").value(),
            "ipv4:127.0.0.1:1,127.0.0.2:2");
  EXPECT_EQ(client::ServerTarget("[::1]:7,[::1]:8").value(), "ipv6:[::1]:7,[::1]:8");
  for (const auto& [servers, names] : std::vector<std::pair<std::string, std::string>>{
           {"127.0.0.1:1,127.0.0.1", "entry 1 \"127.0.0.1\""},
           {"127.0.0.1:1,:2", "entry 1 \":2\""},
           {"127.0.0.1:0,127.0.0.1:2", "entry 0 \"127.0.0.1:0\""},
           {"127.0.0.1:1,127.0.0.1:", "port \"\""},
           {"127.0.0.1:1,[::1]:2", "IPv6"},
           {" ", "empty"}}) {
    const absl::Status status = client::ServerTarget(servers).status();
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << servers;
    EXPECT_TRUE(absl::StartsWith(status.message(), "--server")) << status;
    EXPECT_TRUE(absl::StrContains(status.message(), names)) << status;
  }
  EXPECT_TRUE(absl::StrContains(client::BalancedServiceConfig(), "round_robin"));
  EXPECT_TRUE(absl::StrContains(client::BalancedServiceConfig(), "healthCheckConfig"));
}

TEST(AdvertisedAddressTest, TheListenAddressOrThisHostsName) {
  EXPECT_EQ(AdvertisedAddress("", "127.0.0.1:0", 4321), "127.0.0.1:4321");
  EXPECT_EQ(AdvertisedAddress("gpu1.lab:50051", "0.0.0.0:50051", 50051), "gpu1.lab:50051");
  const std::string wildcard = AdvertisedAddress("", "0.0.0.0:50051", 50051);
  EXPECT_TRUE(absl::EndsWith(wildcard, ":50051")) << wildcard;
  EXPECT_FALSE(absl::StartsWith(wildcard, "0.0.0.0")) << wildcard;
  EXPECT_FALSE(absl::StartsWith(AdvertisedAddress("", "[::]:1", 1), "[::]"));
}

TEST(ServerConfigTest, SessionDirAdvertisedAddressAndDrainTimeout) {
  v1::GroundingServerConfig config;
  ServerSetup setup = MakeServerSetup(config).value();
  EXPECT_TRUE(setup.server.session_dir.empty());
  EXPECT_TRUE(setup.server.advertise_address.empty());
  EXPECT_EQ(setup.server.drain_timeout, absl::Seconds(30));
  config.set_session_dir("/var/lib/p2a/sessions");
  config.set_advertise_address("gpu1.lab:50051");
  config.set_drain_timeout_s(5);
  setup = MakeServerSetup(config).value();
  EXPECT_EQ(setup.server.session_dir, "/var/lib/p2a/sessions");
  EXPECT_EQ(setup.server.advertise_address, "gpu1.lab:50051");
  EXPECT_EQ(setup.server.drain_timeout, absl::Seconds(5));
  for (const char* bad : {"gpu1.lab", "gpu1.lab:"}) {
    config.set_advertise_address(bad);
    const absl::Status status = MakeServerSetup(config).status();
    EXPECT_TRUE(absl::StartsWith(status.message(), "advertise_address:")) << status;
    EXPECT_TRUE(absl::StrContains(status.message(), bad)) << status;
  }
  config.clear_advertise_address();
  config.set_drain_timeout_s(-1);
  EXPECT_TRUE(absl::StartsWith(MakeServerSetup(config).status().message(), "drain_timeout_s:"));
}

}  // namespace
}  // namespace p2a::server
