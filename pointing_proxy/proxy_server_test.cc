// The proxy end to end: p2a-proxy's server in-process on loopback with the oracle backend, asked
// through the generated gRPC client stub about rendered views of a simulated scene.
#include "pointing_proxy/proxy_server.h"

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <future>

#include "absl/strings/match.h"
#include "common/geometry/scan_planner.h"
#include "common/io/image_codec.h"
#include "point2act/v1/pointing.grpc.pb.h"
#include "pointing_proxy/oracle_backend.h"
#include "pointing_proxy/proxy_config.h"
#include "proto/api_convert.h"
#include "sim/ground_truth.h"
#include "sim/renderer.h"

namespace p2a::proxy {
namespace {

namespace v1 = point2act::v1;

constexpr char kScene[] = "office_supplies";

struct View {
  PinholeCamera camera;
  CameraPose pose;
  std::string png;
};

class ProxyServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scenario_ = new sim::Scenario(sim::LoadBuiltinScenario(kScene).value());
    const PinholeCamera camera = D435iColorCamera(320, 180).value();
    ScanOptions scan = ScanOptionsForWorkspace(scenario_->scene.workspace_W().min(),
                                               scenario_->scene.workspace_W().max());
    scan.num_views = 4;
    views_ = new std::vector<View>;
    // The StatusOr is kept: a range-for over a temporary's value() would dangle.
    const absl::StatusOr<std::vector<CameraPose>> poses = PlanScan(scan);
    for (const CameraPose& pose : poses.value()) {
      const sim::RenderedView view = sim::Render(scenario_->scene, camera, pose).value();
      views_->push_back({camera, pose, EncodeColor(view.color, ImageFormat::kPng).value()});
    }
  }
  static void TearDownTestSuite() {
    delete views_;
    delete scenario_;
  }

  // A proxy whose oracle never errs (no pixel noise, no confusion) and answers in 20 ms.
  void SetUp() override {
    sim::OracleOptions oracle;
    oracle.pixel_noise_px = 0;
    oracle.confusion_probability = 0;
    oracle.hidden_confuser_probability = 0;
    oracle.latency_s = 0.02;
    CoreOptions core;
    core.retries = 0;
    ServerOptions options;
    options.listen = "127.0.0.1:0";
    options.workers = 4;
    server_ = ProxyServer::Start(options, std::make_unique<PointingCore>(
                                              OracleBackend::Create(oracle).value(), core))
                  .value();
    channel_ = grpc::CreateChannel("127.0.0.1:" + std::to_string(server_->port()),
                                   grpc::InsecureChannelCredentials());
    stub_ = v1::Pointing::NewStub(channel_);
  }

  static v1::PointRequest Request(const View& view, const std::string& prompt) {
    v1::PointRequest r;
    r.set_image(view.png);
    r.set_prompt(prompt);
    *r.mutable_x_wc() = RigidTransformToProto(view.pose.X_WC());
    *r.mutable_intrinsics() = CameraToProto(view.camera);
    r.set_simulated_scene(kScene);
    return r;
  }

  grpc::Status Point(const v1::PointRequest& request, v1::PointResponse* response,
                     absl::Duration timeout = absl::Seconds(10)) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() +
                         std::chrono::milliseconds(absl::ToInt64Milliseconds(timeout)));
    return stub_->Point(&context, request, response);
  }

  // The call fails with INVALID_ARGUMENT and a message that starts with `field`.
  void ExpectInvalid(const v1::PointRequest& request, const std::string& field) {
    v1::PointResponse response;
    const grpc::Status status = Point(request, &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
        << field << ": " << status.error_message();
    EXPECT_TRUE(absl::StartsWith(status.error_message(), field + ":"))
        << "expected the field " << field << " in: " << status.error_message();
  }

  static sim::Scenario* scenario_;
  static std::vector<View>* views_;
  std::unique_ptr<ProxyServer> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Pointing::Stub> stub_;
};

sim::Scenario* ProxyServerTest::scenario_ = nullptr;
std::vector<View>* ProxyServerTest::views_ = nullptr;

TEST_F(ProxyServerTest, PointsLandOnTheTargetPartInRenderedViews) {
  int answered = 0;
  for (const sim::Prompt& prompt : scenario_->prompts) {
    for (const View& view : *views_) {
      v1::PointResponse response;
      const grpc::Status status = Point(Request(view, prompt.text), &response);
      ASSERT_TRUE(status.ok()) << prompt.text << ": " << status.error_message();
      EXPECT_EQ(response.model(), "oracle");
      EXPECT_GE(response.latency_s(), 0.02);
      for (const v1::ImagePoint& p : response.points()) {
        const Eigen::Vector2d pixel = view.camera.FromNormalized(Eigen::Vector2d(p.x(), p.y()));
        bool on_target = false;
        for (int label : prompt.target_labels) {
          on_target |= sim::PixelOnPart(scenario_->scene, label, view.camera, view.pose, pixel);
        }
        EXPECT_TRUE(on_target) << prompt.text << " at " << pixel.transpose() << ", answer "
                               << response.raw_text();
      }
      answered += response.points_size() > 0;
    }
  }
  // Without noise or confusion the oracle answers wherever the target shows; most views show it.
  EXPECT_GT(answered, static_cast<int>(scenario_->prompts.size() * views_->size()) / 2);
}

TEST_F(ProxyServerTest, ARepeatedRequestComesFromTheCache) {
  const v1::PointRequest request = Request(views_->front(), scenario_->prompts[1].text);
  v1::PointResponse first, second;
  ASSERT_TRUE(Point(request, &first).ok());
  ASSERT_TRUE(Point(request, &second).ok());
  EXPECT_FALSE(first.cached());
  EXPECT_EQ(first.attempts(), 1);
  EXPECT_TRUE(second.cached());
  EXPECT_EQ(second.attempts(), 0);
  EXPECT_EQ(second.raw_text(), first.raw_text());
  EXPECT_EQ(server_->core().cache().hits(), 1);
}

TEST_F(ProxyServerTest, BadInputsAreInvalidArgumentsNamingTheFieldAndTheServerGoesOn) {
  const View& view = views_->front();
  const std::string prompt = scenario_->prompts[0].text;
  v1::PointRequest r = Request(view, prompt);

  r.set_image("");
  ExpectInvalid(r, "image");
  r.set_image("\x89PNG but not really an image");
  ExpectInvalid(r, "image");
  r = Request(view, "   ");
  ExpectInvalid(r, "prompt");
  r = Request(view, std::string(10240, 'a'));
  ExpectInvalid(r, "prompt");
  r = Request(view, "the unicorn on the table");  // not a prompt of the scene: no ground truth
  ExpectInvalid(r, "prompt");
  r = Request(view, prompt);
  r.set_simulated_scene("moon_base");
  ExpectInvalid(r, "simulated_scene");
  r.clear_simulated_scene();
  ExpectInvalid(r, "simulated_scene");
  r = Request(view, prompt);
  r.clear_x_wc();
  ExpectInvalid(r, "X_WC");
  r = Request(view, prompt);
  r.mutable_x_wc()->mutable_rotation()->set_w(0);
  r.mutable_x_wc()->mutable_rotation()->set_x(0);
  r.mutable_x_wc()->mutable_rotation()->set_y(0);
  r.mutable_x_wc()->mutable_rotation()->set_z(0);
  ExpectInvalid(r, "X_WC.rotation");
  r = Request(view, prompt);
  r.mutable_intrinsics()->set_width(640);
  ExpectInvalid(r, "intrinsics");
  r = Request(view, prompt);
  r.mutable_intrinsics()->set_fx(0);
  ExpectInvalid(r, "intrinsics");
  r = Request(view, prompt);
  r.clear_intrinsics();
  ExpectInvalid(r, "intrinsics");
  r = Request(view, prompt);
  r.set_model("gpt-9");
  ExpectInvalid(r, "model");

  // Still serving.
  v1::PointResponse response;
  const grpc::Status status = Point(Request(view, prompt), &response);
  EXPECT_TRUE(status.ok()) << status.error_message();
}

TEST_F(ProxyServerTest, AnswersPastTheCallsDeadlineAreDeadlineExceeded) {
  // The oracle takes 20 ms; a 5 ms deadline cannot be met.
  v1::PointResponse response;
  const grpc::Status status =
      Point(Request(views_->front(), scenario_->prompts[2].text), &response, absl::Milliseconds(5));
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << status.error_message();
  // And the next call with time enough is answered.
  EXPECT_TRUE(Point(Request(views_->front(), scenario_->prompts[2].text), &response).ok());
}

TEST_F(ProxyServerTest, ServesGetInfoAndTheHealthService) {
  grpc::ClientContext context;
  v1::GetInfoResponse info;
  ASSERT_TRUE(stub_->GetInfo(&context, v1::GetInfoRequest(), &info).ok());
  EXPECT_EQ(info.backend(), "oracle");
  EXPECT_EQ(info.default_model(), "oracle");
  ASSERT_EQ(info.models_size(), 1);
  EXPECT_EQ(info.point_formats().at("oracle"), "molmo");

  // grpc.health.v1.Health/Check with an empty HealthCheckRequest; the reply's field 1 (status)
  // is SERVING = 1: the bytes 08 01. Raw bytes, since Debian ships no generated health stubs.
  grpc::GenericStub generic(channel_);
  grpc::ClientContext health_context;
  grpc::Slice empty("");  // a ByteBuffer without a slice is not a message
  grpc::ByteBuffer request(&empty, 1), reply;
  std::promise<grpc::Status> done;
  generic.UnaryCall(&health_context, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request,
                    &reply, [&done](grpc::Status s) { done.set_value(s); });
  const grpc::Status status = done.get_future().get();
  ASSERT_TRUE(status.ok()) << status.error_message();
  std::vector<grpc::Slice> slices;
  ASSERT_TRUE(reply.Dump(&slices).ok());
  std::string bytes;
  for (const grpc::Slice& s : slices)
    bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  EXPECT_EQ(bytes, std::string("\x08\x01", 2));
}

TEST(ProxyConfig, DefaultsAndErrorsThatNameTheField) {
  v1::PointingProxyConfig config;
  config.mutable_oracle()->set_latency_s(0);
  absl::StatusOr<ProxySetup> setup = MakeProxySetup(config);
  ASSERT_TRUE(setup.ok()) << setup.status();
  EXPECT_EQ(setup->backend->name(), "oracle");
  EXPECT_EQ(setup->server.listen, "0.0.0.0:50061");
  EXPECT_EQ(setup->core.timeout, absl::Seconds(30));
  EXPECT_EQ(setup->core.max_concurrency_per_host, 4);
  EXPECT_EQ(setup->core.retries, 2);
  config.set_retries(0);  // set, so no retries rather than the default
  EXPECT_EQ(MakeProxySetup(config).value().core.retries, 0);

  config.set_backend("openai");
  setup = MakeProxySetup(config);
  EXPECT_TRUE(absl::StartsWith(setup.status().message(), "models:")) << setup.status();
  v1::PointingModelConfig* model = config.add_models();
  model->set_name("allenai/Molmo2-8B");
  model->set_base_url("http://127.0.0.1:1");
  setup = MakeProxySetup(config);
  ASSERT_TRUE(setup.ok()) << setup.status();
  EXPECT_EQ(setup->backend->models().front().format, PointFormat::kMolmo2);
  EXPECT_EQ(setup->backend->models().front().host, "http://127.0.0.1:1");
  model->set_point_format("llava");
  EXPECT_TRUE(
      absl::StartsWith(MakeProxySetup(config).status().message(), "models[0].point_format"));
  model->clear_point_format();
  model->set_api_key_env("P2A_TEST_KEY_THAT_IS_NOT_SET");
  EXPECT_TRUE(absl::StartsWith(MakeProxySetup(config).status().message(), "models[0].api_key_env"));

  config = v1::PointingProxyConfig();
  config.set_timeout_s(-1);
  EXPECT_TRUE(absl::StartsWith(MakeProxySetup(config).status().message(), "timeout_s"));
  // Positive, but a zero Duration: every MLLM call would time out at once.
  config.set_timeout_s(1e-300);
  EXPECT_TRUE(absl::StartsWith(MakeProxySetup(config).status().message(), "timeout_s"));
  config = v1::PointingProxyConfig();
  config.set_max_backoff_s(1e-12);
  EXPECT_TRUE(absl::StartsWith(MakeProxySetup(config).status().message(), "max_backoff_s"));
  // The first wait may not exceed the longest: 0.2 s default against 0.1 s, and both set.
  config = v1::PointingProxyConfig();
  config.set_max_backoff_s(0.1);
  absl::Status backoff = MakeProxySetup(config).status();
  EXPECT_TRUE(absl::StartsWith(backoff.message(), "backoff_s: 0.2 s")) << backoff;
  EXPECT_TRUE(absl::StrContains(backoff.message(), "max_backoff_s (0.1 s)")) << backoff;
  config.set_backoff_s(3);
  config.set_max_backoff_s(2);
  backoff = MakeProxySetup(config).status();
  EXPECT_TRUE(absl::StartsWith(backoff.message(), "backoff_s: 3 s")) << backoff;
  config.set_max_backoff_s(3);
  EXPECT_TRUE(MakeProxySetup(config).ok());  // equal is fine
  config = v1::PointingProxyConfig();
  config.set_retries(11);
  EXPECT_TRUE(absl::StartsWith(MakeProxySetup(config).status().message(), "retries"));
  config = v1::PointingProxyConfig();
  config.set_backend("llama");
  EXPECT_TRUE(absl::StartsWith(MakeProxySetup(config).status().message(), "backend"));
  config = v1::PointingProxyConfig();
  config.mutable_oracle()->set_preset("impossible");
  EXPECT_TRUE(absl::StartsWith(MakeProxySetup(config).status().message(), "oracle.preset"));
}

TEST(ProxyConfig, ByteLimitsHaveDefaultsAndRanges) {
  v1::PointingProxyConfig config;
  EXPECT_EQ(MakeProxySetup(config).value().server.max_decoded_image_bytes, 64 << 20);
  config.set_max_decoded_image_bytes(1000);
  EXPECT_EQ(MakeProxySetup(config).value().server.max_decoded_image_bytes, 1000);
  config.set_max_decoded_image_bytes(-1);
  EXPECT_TRUE(
      absl::StartsWith(MakeProxySetup(config).status().message(), "max_decoded_image_bytes: -1"));
  config = v1::PointingProxyConfig();
  config.set_backend("openai");
  v1::PointingModelConfig* model = config.add_models();
  model->set_name("molmo");
  model->set_base_url("http://127.0.0.1:1");
  EXPECT_TRUE(MakeProxySetup(config).ok());
  config.set_max_reply_bytes(-5);
  EXPECT_TRUE(absl::StartsWith(MakeProxySetup(config).status().message(), "max_reply_bytes: -5"));
}

// gRPC's default SO_REUSEPORT let a second proxy share a port, and clients reached either.
TEST(ProxyServer, ASecondProxyOnTheSamePortFailsNamingTheAddress) {
  auto oracle_core = [] {
    return std::make_unique<PointingCore>(OracleBackend::Create(sim::OracleOptions()).value(),
                                          CoreOptions());
  };
  ServerOptions options;
  options.listen = "127.0.0.1:0";
  options.workers = 1;
  std::unique_ptr<ProxyServer> first = ProxyServer::Start(options, oracle_core()).value();
  options.listen = "127.0.0.1:" + std::to_string(first->port());
  const absl::StatusOr<std::unique_ptr<ProxyServer>> second =
      ProxyServer::Start(options, oracle_core());
  ASSERT_FALSE(second.ok()) << "a second proxy serves on " << options.listen;
  EXPECT_EQ(second.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_TRUE(absl::StrContains(second.status().message(), options.listen)) << second.status();
}

}  // namespace
}  // namespace p2a::proxy
