// p2a-server end to end: the proxy (oracle MLLM) and the server in-process on loopback, scenarios
// grounded through the real gRPC stream and compared with what the library computes in-process
// on the same frames and answers; pipelining seen in the events' timestamps; bad inputs; the
// unary calls; disconnects, cancellation and deadlines.
#include "server/service/grounding_server.h"

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <opencv2/core.hpp>
#include <thread>

#include "absl/strings/match.h"
#include "common/geometry/scan_planner.h"
#include "common/io/dataset.h"
#include "common/io/image_codec.h"
#include "common/io/ply.h"
#include "common/pointing/relevancy_mask.h"
#include "proto/api_convert.h"
#include "server/field/single_view.h"
#include "server/field/tsdf/rgbd_field.h"
#include "server/service/server_config.h"
#include "server/testing/loopback_stack.h"
#include "sim/ground_truth.h"
#include "sim/renderer.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;
using testing::GroundRun;
using testing::RunGround;

constexpr char kScene[] = "office_supplies";
constexpr double kLatencyS = 0.05;
constexpr double kVoxel = 0.004;  // the tests' fields: an eighth of the 2 mm default's voxels

class GroundingServerTest : public ::testing::Test {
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

  // An oracle that never errs, so that answers land on the target.
  void StartStack(double latency_s = kLatencyS, int max_frames = 6) {
    testing::LoopbackOptions options;
    options.oracle.pixel_noise_px = 0;
    options.oracle.confusion_probability = 0;
    options.oracle.hidden_confuser_probability = 0;
    options.oracle.latency_s = latency_s;
    options.server.limits.max_frames = max_frames;
    options.server.store.session_ttl = absl::Seconds(60);
    stack_ = testing::LoopbackStack::Start(std::move(options)).value();
  }
  void SetUp() override { StartStack(); }

  v1::SessionConfig Config(const std::vector<std::string>& prompts,
                           v1::GroundingMode mode = v1::GROUNDING_MODE_RGBD) const {
    v1::SessionConfig config = testing::SimConfig(*scenario_, prompts, *camera_, mode);
    config.mutable_options()->set_voxel_size_m(kVoxel);
    return config;
  }
  std::string Prompt(int i) const { return scenario_->prompts[i].text; }
  v1::Grounding::Stub& stub() { return stack_->stub(); }

  std::vector<std::string> SessionIds() {
    grpc::ClientContext context;
    v1::ListSessionsResponse response;
    EXPECT_TRUE(stub().ListSessions(&context, {}, &response).ok());
    std::vector<std::string> ids;
    for (const v1::SessionSummary& s : response.sessions()) ids.push_back(s.session_id());
    return ids;
  }
  // Waits up to 5 s for the session to leave the server's list.
  bool Freed(const std::string& id) {
    for (int i = 0; i < 100; ++i) {
      const std::vector<std::string> ids = SessionIds();
      if (std::find(ids.begin(), ids.end(), id) == ids.end()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }

  static sim::Scenario* scenario_;
  static PinholeCamera* camera_;
  static std::vector<v1::Frame>* frames_;
  std::unique_ptr<testing::LoopbackStack> stack_;
};

sim::Scenario* GroundingServerTest::scenario_ = nullptr;
PinholeCamera* GroundingServerTest::camera_ = nullptr;
std::vector<v1::Frame>* GroundingServerTest::frames_ = nullptr;

// The MLLM's points per (frame index, prompt) from a run's events.
std::map<std::pair<int, int>, std::vector<Eigen::Vector2d>> PointsOf(const GroundRun& run) {
  std::map<std::pair<int, int>, std::vector<Eigen::Vector2d>> out;
  for (const v1::GroundEvent& e : run.events) {
    if (!e.has_points()) continue;
    auto& points = out[{e.points().frame_index(), e.points().prompt_index()}];
    for (const v1::ImagePoint& p : e.points().points()) points.emplace_back(p.x(), p.y());
  }
  return out;
}

PosedFrame Decode(const v1::Frame& f) {
  PosedFrame frame;
  frame.color = DecodeColor(f.color()).value();
  frame.depth = DecodeDepthPng(f.depth().png(), f.depth().metres_per_unit()).value();
  frame.camera = CameraFromProto(f.intrinsics(), "intrinsics").value();
  frame.pose = CameraPose::FromWorldFromCamera(RigidTransformFromProto(f.x_wc(), "X_WC").value());
  return frame;
}

struct LibraryAnswer {
  size_t cloud_points = 0;
  std::vector<FieldAnswer> answers;
  std::vector<double> agreement;
};

// What the library computes in-process on the same frames and MLLM answers.
LibraryAnswer InProcess(const std::vector<v1::Frame>& frames, const v1::SessionConfig& config,
                        const GroundRun& run) {
  const auto points = PointsOf(run);
  const v1::Workspace& w = config.workspace();
  const Eigen::AlignedBox3d box(Eigen::Vector3d(w.min().x(), w.min().y(), w.min().z()),
                                Eigen::Vector3d(w.max().x(), w.max().y(), w.max().z()));
  RgbdFieldOptions options;
  options.voxel_size_m = config.options().voxel_size_m();
  std::unique_ptr<RgbdField> field = RgbdField::Create(box, config.prompts_size(), options).value();
  std::vector<PosedFrame> decoded;
  for (const v1::Frame& f : frames) {
    decoded.push_back(Decode(f));
    EXPECT_TRUE(field->AddFrame(decoded.back()).ok());
  }
  LibraryAnswer out;
  for (int p = 0; p < config.prompts_size(); ++p) {
    for (size_t i = 0; i < frames.size(); ++i) {
      const PinholeCamera& c = decoded[i].camera;
      EXPECT_TRUE(field
                      ->AddMask(static_cast<int>(i), p,
                                RelevancyMask(points.at({frames[i].index(), p}), c.width(),
                                              c.height(), MaskSigmaPx(c.width(), 4)))
                      .ok());
    }
  }
  const PointCloud cloud = field->ExtractCloud().value();
  out.cloud_points = cloud.size();
  for (int p = 0; p < config.prompts_size(); ++p) {
    std::vector<ViewAnswer> views;
    for (size_t i = 0; i < frames.size(); ++i) {
      views.push_back({decoded[i].camera, decoded[i].pose, decoded[i].depth,
                       points.at({frames[i].index(), p})});
    }
    out.answers.push_back(FindAnswer(cloud, RelevancyChannelName(p), {}, views).value());
    out.agreement.push_back(AgreementScore(out.answers.back().best_W, views).score);
  }
  return out;
}

Eigen::Vector3d ToEigen(const v1::Vec3& v) { return {v.x(), v.y(), v.z()}; }

// The point lies within 1 cm of one of the prompt's target parts.
bool OnTarget(const sim::Scenario& scenario, int prompt, const v1::Vec3& p_W) {
  for (int label : scenario.prompts[prompt].target_labels) {
    if (sim::DistanceToPart(scenario.scene, label, ToEigen(p_W)) < 0.01) return true;
  }
  return false;
}

TEST_F(GroundingServerTest, GroundsAScenarioAsTheLibraryDoesInProcess) {
  v1::SessionConfig config = Config({Prompt(0), Prompt(1)});
  config.mutable_options()->set_stream_point_cloud(true);
  const GroundRun run = RunGround(stub(), config, *frames_);
  ASSERT_TRUE(run.status.ok()) << run.status.error_message();
  const std::optional<v1::GroundingResult> result = run.result();
  ASSERT_TRUE(result.has_value());
  EXPECT_EQ(result->state(), v1::SESSION_STATE_DONE);
  EXPECT_EQ(result->frames_used(), 4);
  ASSERT_EQ(result->prompts_size(), 2);

  // Events: started first, each frame accepted, a points event per frame and prompt, the cloud
  // before the result, the result last.
  ASSERT_FALSE(run.events.empty());
  EXPECT_TRUE(run.events.front().has_started());
  EXPECT_TRUE(run.events.back().has_result());
  int accepted = 0, points = 0, cloud_at = -1;
  for (size_t i = 0; i < run.events.size(); ++i) {
    const v1::GroundEvent& e = run.events[i];
    EXPECT_EQ(e.session_id(), run.session_id());
    EXPECT_FALSE(e.has_error()) << e.error().message();
    accepted += e.has_frame_accepted();
    points += e.has_points();
    if (e.has_cloud_ready()) cloud_at = static_cast<int>(i);
  }
  EXPECT_EQ(accepted, 4);
  EXPECT_EQ(points, 8);
  ASSERT_GE(cloud_at, 0);

  const LibraryAnswer library = InProcess(*frames_, config, run);
  const v1::PointCloudReady& cloud = run.events[cloud_at].cloud_ready();
  EXPECT_EQ(cloud.num_points(), static_cast<int64_t>(library.cloud_points));
  EXPECT_FALSE(cloud.ply().empty());
  for (int p = 0; p < 2; ++p) {
    const v1::PromptResult& got = result->prompts(p);
    const FieldAnswer& want = library.answers[p];
    EXPECT_EQ(got.prompt(), Prompt(p));
    ASSERT_EQ(got.modes_size(), static_cast<int>(want.modes.size())) << "prompt " << p;
    const Eigen::Vector3d best = want.best_W.cast<double>(),
                          surface = want.surface_W.cast<double>();
    EXPECT_EQ(ToEigen(got.modes(0).p_w()), best) << "prompt " << p;
    EXPECT_EQ(ToEigen(got.modes(0).surface_p_w()), surface);
    EXPECT_FLOAT_EQ(got.modes(0).relevancy(), want.best_relevancy);
    EXPECT_DOUBLE_EQ(got.agreement(), library.agreement[p]);
    EXPECT_TRUE(OnTarget(*scenario_, p, got.modes(0).p_w())) << Prompt(p);
  }
  // Every stage is timed.
  std::vector<std::string> stages;
  for (const v1::StageTiming& t : result->timings()) stages.push_back(t.stage());
  for (const char* stage : {"decode", "mllm", "pointing_wait", "fusion", "extraction", "answer",
                            "grasp", "after_capture"}) {
    EXPECT_NE(std::find(stages.begin(), stages.end(), stage), stages.end()) << stage;
  }
  EXPECT_GT(result->total_s(), 0);
  // Grasps from server/grasp's generator, ranked per prompt: indices into the result's list, the
  // API's fields filled from the same grasp.
  ASSERT_GT(result->prompts(0).grasp_indices_size(), 0);
  for (int p = 0; p < 2; ++p) {
    double best = 0;
    for (int i : result->prompts(p).grasp_indices()) {
      ASSERT_LT(i, result->grasps_size());
      best = std::max(best, result->grasps(i).closing_relevancy());
    }
    EXPECT_GT(best, 0);
    // Those holding the field's answer first (unless of poor quality: those rank with the rest),
    // each group in tiers of 20% of the best closing relevancy (25% of the best listed: the best
    // of all may rank below the cut within the first tier, and the listed one is above 80% of
    // it). A grasp holding the answer holds it across its closing direction.
    const v1::Vec3& answer = result->prompts(p).modes(0).surface_p_w();
    const Eigen::Vector3d answer_W(answer.x(), answer.y(), answer.z());
    double last = 2;
    bool holding = true;
    for (int i : result->prompts(p).grasp_indices()) {
      const v1::Grasp& g = result->grasps(i);
      if (g.holds_answer()) {
        absl::StatusOr<RigidTransform> X_WG = RigidTransformFromProto(g.x_wg(), "X_WG");
        ASSERT_TRUE(X_WG.ok());
        EXPECT_LE(std::abs((X_WG->inverse() * answer_W).y()), g.width_m() / 2 + 0.0051);
      }
      if (!g.holds_answer() && holding) {
        holding = false;
        last = 2;
      }
      EXPECT_LE(g.closing_relevancy(), last + 0.25 * best) << "ranked by closing relevancy";
      last = g.closing_relevancy();
    }
  }
  const v1::Grasp& best = result->grasps(result->prompts(0).grasp_indices(0));
  EXPECT_TRUE(RigidTransformFromProto(best.x_wg(), "X_WG").ok());
  ASSERT_EQ(best.graspnet_array_size(), 17);
  EXPECT_FLOAT_EQ(best.graspnet_array(1), best.width_m());
  EXPECT_FLOAT_EQ(best.graspnet_array(13), best.x_wg().translation().x());
  EXPECT_GT(best.pre_grasp_distance_m(), 0);

  // The unary calls see the finished session.
  grpc::ClientContext context;
  v1::GetResultRequest get;
  get.set_session_id(run.session_id());
  v1::GroundingResult fetched;
  ASSERT_TRUE(stub().GetResult(&context, get, &fetched).ok());
  EXPECT_EQ(fetched.SerializeAsString(), result->SerializeAsString());
  const std::vector<std::string> ids = SessionIds();
  EXPECT_NE(std::find(ids.begin(), ids.end(), run.session_id()), ids.end());
}

TEST_F(GroundingServerTest, SingleViewModeUnprojectsTheChosenViewsAnswer) {
  v1::SessionConfig config = Config({Prompt(0)}, v1::GROUNDING_MODE_SINGLE_VIEW);
  config.mutable_options()->set_single_view_frame(2);
  const GroundRun run = RunGround(stub(), config, *frames_);
  ASSERT_TRUE(run.status.ok()) << run.status.error_message();
  const v1::GroundingResult result = run.result().value();
  const PosedFrame frame = Decode((*frames_)[2]);
  const std::optional<Eigen::Vector3d> want =
      UnprojectSingleView({frame.camera, frame.pose, frame.depth, PointsOf(run).at({2, 0})});
  ASSERT_TRUE(want.has_value());
  ASSERT_EQ(result.prompts(0).modes_size(), 1);
  // Reported in single precision, as the field's points are.
  const Eigen::Vector3d want_reported = want->cast<float>().cast<double>();
  EXPECT_EQ(ToEigen(result.prompts(0).modes(0).p_w()), want_reported);
}

TEST_F(GroundingServerTest, EachPointingRequestLeavesBeforeTheNextFrameArrives) {
  constexpr double kLatency = 0.4, kInterval = 0.3;
  StartStack(kLatency);
  const GroundRun run = RunGround(stub(), Config({Prompt(0)}), *frames_,
                                  {.frame_interval_s = kInterval, .deadline_s = std::nullopt});
  ASSERT_TRUE(run.status.ok()) << run.status.error_message();
  // Server clock: frame k arrives about k * kInterval after frame 0. A frame is accepted after its
  // pointing request has left, so the request left before the next frame came.
  std::map<int, double> accepted_s, answered_s;
  for (const v1::GroundEvent& e : run.events) {
    if (e.has_frame_accepted()) accepted_s[e.frame_accepted().frame_index()] = e.time_s();
    if (e.has_points()) answered_s[e.points().frame_index()] = e.time_s();
  }
  ASSERT_EQ(accepted_s.size(), 4u);
  ASSERT_EQ(answered_s.size(), 4u);
  for (int k = 0; k < 4; ++k) {
    if (k < 3) {
      EXPECT_LT(accepted_s[k], (k + 1) * kInterval) << "frame " << k;
    }
    EXPECT_GE(answered_s[k], accepted_s[k] + 0.9 * kLatency) << "frame " << k;
  }
  // The first answers came during the capture, before the last frame was even sent.
  EXPECT_LT(answered_s[0], 3 * kInterval);
  // After the capture only the last answer's wait remains, not four MLLM calls.
  const v1::GroundingResult result = run.result().value();
  for (const v1::StageTiming& t : result.timings()) {
    if (t.stage() == "after_capture") {
      EXPECT_LT(t.duration_s(), 2 * kLatency + 1.0);
    }
  }
  EXPECT_LT(result.total_s(), 3 * kInterval + 2 * kLatency + 1.0);
}

TEST_F(GroundingServerTest, AddPromptEqualsAFreshSessionWithBothPrompts) {
  constexpr double kLatency = 0.3;
  StartStack(kLatency);
  // The proxy caches answers: the fresh session runs after AddPrompt, so that AddPrompt's MLLM
  // calls are not answered from the cache.
  const GroundRun first = RunGround(stub(), Config({Prompt(0)}), *frames_);
  ASSERT_TRUE(first.status.ok()) << first.status.error_message();

  v1::AddPromptRequest request;
  request.set_session_id(first.session_id());
  request.set_prompt(Prompt(2));
  v1::AddPromptResponse response;
  grpc::ClientContext context;
  const auto start = std::chrono::steady_clock::now();
  const grpc::Status status = stub().AddPrompt(&context, request, &response);
  const double took_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(status.ok()) << status.error_message();
  const GroundRun fresh = RunGround(stub(), Config({Prompt(0), Prompt(2)}), *frames_);
  ASSERT_TRUE(fresh.status.ok()) << fresh.status.error_message();
  EXPECT_EQ(response.prompt_index(), 1);
  EXPECT_EQ(response.points_size(), 4);
  ASSERT_EQ(response.result().prompts_size(), 2);
  const v1::PromptResult& added = response.result().prompts(1);
  const v1::GroundingResult fresh_result = fresh.result().value();
  const v1::PromptResult& want = fresh_result.prompts(1);
  EXPECT_EQ(added.prompt(), Prompt(2));
  EXPECT_EQ(added.SerializeAsString(), want.SerializeAsString());
  EXPECT_TRUE(OnTarget(*scenario_, 2, added.modes(0).p_w()));
  // The first prompt's answer is untouched by the refit.
  EXPECT_EQ(response.result().prompts(0).SerializeAsString(),
            first.result().value().prompts(0).SerializeAsString());
  // The MLLM is asked about all views at once: about one latency, plus the refit (generous
  // here for the loaded test machine; p2a-bench pipeline measures it).
  EXPECT_LT(took_s, kLatency + 1.5);
  std::cout << "AddPrompt took " << took_s << " s with a " << kLatency << " s MLLM\n";
}

TEST_F(GroundingServerTest, ExportRoundTripsThroughTheNerfstudioLoader) {
  const GroundRun run = RunGround(stub(), Config({Prompt(0)}), *frames_);
  ASSERT_TRUE(run.status.ok());
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("p2a_export_test_" + run.session_id());
  std::filesystem::remove_all(dir);
  grpc::ClientContext context;
  v1::ExportSessionRequest request;
  request.set_session_id(run.session_id());
  std::unique_ptr<grpc::ClientReader<v1::DatasetFileChunk>> reader =
      stub().ExportSession(&context, request);
  v1::DatasetFileChunk chunk;
  std::map<std::string, int64_t> sizes;
  while (reader->Read(&chunk)) {
    const std::filesystem::path path = dir / chunk.path();
    std::filesystem::create_directories(path.parent_path());
    std::fstream file(path, std::ios::binary | std::ios::in | std::ios::out |
                                (chunk.offset() == 0 ? std::ios::trunc : std::ios::openmode()));
    file.seekp(chunk.offset());
    file.write(chunk.data().data(), static_cast<std::streamsize>(chunk.data().size()));
    if (chunk.last()) sizes[chunk.path()] = chunk.file_size();
  }
  ASSERT_TRUE(reader->Finish().ok());
  for (const auto& [path, size] : sizes) {
    EXPECT_EQ(static_cast<int64_t>(std::filesystem::file_size(dir / path)), size) << path;
  }

  const Dataset dataset = Dataset::Open(dir).value();
  EXPECT_EQ(dataset.format(), DatasetFormat::kNerfstudio);
  ASSERT_EQ(dataset.size(), frames_->size());
  for (size_t i = 0; i < dataset.size(); ++i) {
    const PosedFrame loaded = dataset.Load(i).value();
    const PosedFrame sent = Decode((*frames_)[i]);
    EXPECT_TRUE(loaded.pose.X_WC().matrix().isApprox(sent.pose.X_WC().matrix(), 1e-5)) << i;
    EXPECT_NEAR(loaded.camera.intrinsics().cx, sent.camera.intrinsics().cx, 1e-4);
    EXPECT_EQ(cv::norm(loaded.color, sent.color, cv::NORM_INF), 0) << i;
    EXPECT_LT(cv::norm(loaded.depth, sent.depth, cv::NORM_INF), 1e-4) << i;
    const std::filesystem::path mask = dir / "masks" / (loaded.id + "_prompt0.png");
    ASSERT_TRUE(std::filesystem::exists(mask)) << mask;
  }
  const PointCloud cloud = ReadPly(dir / "point_cloud.ply").value();
  EXPECT_GT(cloud.size(), 1000u);
  EXPECT_EQ(cloud.channels.count("relevancy_0"), 1u);
  std::filesystem::remove_all(dir);
}

// A frame with one field spoilt gets a non-fatal error naming that field; the session goes on
// with its other frames.
TEST_F(GroundingServerTest, BadFramesAreNonFatalErrorsNamingTheField) {
  struct Case {
    std::string field;
    std::function<void(v1::Frame*)> spoil;
    v1::GroundingMode mode = v1::GROUNDING_MODE_RGBD;
    int code = grpc::StatusCode::INVALID_ARGUMENT;
  };
  const std::vector<Case> cases = {
      {"frame.color", [](v1::Frame* f) { f->set_color("\x89PNG not an image"); }},
      {"frame.color", [](v1::Frame* f) { f->set_color(""); }},
      {"frame.color", [](v1::Frame* f) { f->mutable_intrinsics()->set_width(640); }},
      {"frame.intrinsics", [](v1::Frame* f) { f->mutable_intrinsics()->set_fx(0); }},
      {"frame.depth.metres_per_unit",
       [](v1::Frame* f) { f->mutable_depth()->clear_metres_per_unit(); }},
      {"frame.depth.png", [](v1::Frame* f) { f->mutable_depth()->set_png("not a png"); }},
      {"frame.depth", [](v1::Frame* f) { f->clear_depth(); }},
      {"frame.depth", [](v1::Frame* f) { f->clear_depth(); }, v1::GROUNDING_MODE_SINGLE_VIEW},
      {"frame.X_WC", [](v1::Frame* f) { f->clear_x_wc(); }},
      {"frame.X_WC.rotation",
       [](v1::Frame* f) { f->mutable_x_wc()->mutable_rotation()->set_w(3); }},
      {"frame.X_WC.rotation",
       [](v1::Frame* f) { f->mutable_x_wc()->mutable_rotation()->set_x(std::nan("")); }},
      {"frame.X_WC.translation",
       [](v1::Frame* f) { f->mutable_x_wc()->mutable_translation()->set_y(std::nan("")); }},
      {"frame.index", [](v1::Frame* f) { f->set_index(0); }},  // after frame 0: not increasing
      {"frame.index", [](v1::Frame* f) { f->set_index(-3); }},
  };
  for (const Case& c : cases) {
    std::vector<v1::Frame> frames = {(*frames_)[0], (*frames_)[1], (*frames_)[2]};
    c.spoil(&frames[1]);
    const GroundRun run = RunGround(stub(), Config({Prompt(0)}, c.mode), frames);
    SCOPED_TRACE(c.field);
    ASSERT_TRUE(run.status.ok()) << run.status.error_message();
    int errors = 0;
    for (const v1::GroundEvent& e : run.events) {
      if (!e.has_error()) continue;
      ++errors;
      EXPECT_EQ(e.error().code(), c.code);
      EXPECT_FALSE(e.error().fatal());
      EXPECT_EQ(e.error().field(), c.field) << e.error().message();
      EXPECT_TRUE(absl::StartsWith(e.error().message(), c.field + ":")) << e.error().message();
    }
    EXPECT_EQ(errors, 1);
    ASSERT_TRUE(run.result().has_value());
    EXPECT_EQ(run.result()->frames_used(), 2);
  }
}

// The message limit holds a 1280x720 frame whose PNGs do not compress (over gRPC's default 4 MB);
// a larger image is refused by its header, a larger message by gRPC, and the server goes on.
TEST_F(GroundingServerTest, A1280x720FrameFitsAndLargerOnesAreRefused) {
  const PinholeCamera camera = D435iColorCamera(1280, 720).value();
  const CameraPose pose = Decode((*frames_)[0]).pose;
  cv::Mat color(720, 1280, CV_8UC3), depth(720, 1280, CV_32FC1);
  cv::randu(color, 0, 256);
  cv::randu(depth, 0.01, 0.65);  // every 10 um step: the 16-bit PNG cannot shrink either
  v1::Frame big = testing::FrameToProto({"", color, depth, camera, pose, 0}, 0);
  big.mutable_depth()->set_png(EncodeDepthPng(depth, 1e-5).value());
  big.mutable_depth()->set_metres_per_unit(1e-5);
  ASSERT_GT(big.ByteSizeLong(), 4u << 20);
  v1::SessionConfig config = Config({Prompt(0)});
  config.clear_intrinsics();
  // The frame is taken (what noise makes of the field does not matter here).
  const GroundRun run = RunGround(stub(), config, {big});
  bool accepted = false;
  for (const v1::GroundEvent& e : run.events) {
    accepted |= e.has_frame_accepted();
    EXPECT_FALSE(e.has_error() && e.error().frame_index() == 0) << e.error().message();
  }
  EXPECT_TRUE(accepted);

  cv::Mat wide(720, 1281, CV_8UC3, cv::Scalar(90, 90, 90));
  v1::Frame too_wide = big;
  too_wide.set_color(EncodeColor(wide, ImageFormat::kPng).value());
  const GroundRun refused = RunGround(stub(), config, {too_wide});
  bool named = false;
  for (const v1::GroundEvent& e : refused.events) {
    named |= e.has_error() && e.error().field() == "frame.color" &&
             absl::StrContains(e.error().message(), "1281x720");
  }
  EXPECT_TRUE(named);

  v1::Frame huge = big;
  huge.set_color(std::string(9 << 20, 'x'));
  const GroundRun dropped = RunGround(stub(), config, {huge});
  EXPECT_EQ(dropped.status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_TRUE(RunGround(stub(), Config({Prompt(0)}), {(*frames_)[0]}).status.ok());
}

TEST_F(GroundingServerTest, TooManyFramesAreRefusedAndTheSessionGoesOn) {
  std::vector<v1::Frame> frames;
  for (int i = 0; i < 8; ++i) {  // the stack's limit is 6
    frames.push_back((*frames_)[i % frames_->size()]);
    frames.back().set_index(i);
  }
  const GroundRun run = RunGround(stub(), Config({Prompt(0)}), frames);
  ASSERT_TRUE(run.status.ok()) << run.status.error_message();
  int refused = 0;
  for (const v1::GroundEvent& e : run.events) {
    if (!e.has_error()) continue;
    ++refused;
    EXPECT_EQ(e.error().code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
    EXPECT_EQ(e.error().field(), "frame");
    EXPECT_FALSE(e.error().fatal());
  }
  EXPECT_EQ(refused, 2);
  EXPECT_EQ(run.result().value().frames_used(), 6);
}

// A bad config or a stream out of order ends the call with the code and a message naming the
// field, while another session on the server is unaffected.
TEST_F(GroundingServerTest, BadSessionsFailNamingTheFieldAndOthersGoOn) {
  std::optional<GroundRun> good;
  std::thread other([&] {
    good = RunGround(stub(), Config({Prompt(0)}), *frames_,
                     {.frame_interval_s = 0.1, .deadline_s = std::nullopt});
  });
  struct Case {
    std::string field;
    std::function<void(v1::SessionConfig*)> spoil;
    grpc::StatusCode code = grpc::StatusCode::INVALID_ARGUMENT;
  };
  const std::vector<Case> cases = {
      {"config.prompts[0]", [](v1::SessionConfig* c) { c->set_prompts(0, " "); }},
      {"config.prompts[0]",
       [](v1::SessionConfig* c) { c->set_prompts(0, std::string(10240, 'a')); }},
      {"config.prompts", [](v1::SessionConfig* c) { c->clear_prompts(); }},
      {"config.mode", [](v1::SessionConfig* c) { c->set_mode(v1::GROUNDING_MODE_UNSPECIFIED); }},
      {"config.options.nerf_iterations",
       [](v1::SessionConfig* c) { c->mutable_options()->set_nerf_iterations(1 << 30); }},
      {"config.workspace", [](v1::SessionConfig* c) { c->clear_workspace(); }},
      {"config.workspace",
       [](v1::SessionConfig* c) { c->mutable_workspace()->mutable_max()->set_x(-9); }},
      {"config.intrinsics", [](v1::SessionConfig* c) { c->mutable_intrinsics()->set_width(4000); }},
      {"config.options.voxel_size_m",
       [](v1::SessionConfig* c) { c->mutable_options()->set_voxel_size_m(1); }},
      {"config.options.voxel_size_m",
       [](v1::SessionConfig* c) { c->mutable_options()->set_voxel_size_m(0.0005); }},
      {"config.options.max_modes",
       [](v1::SessionConfig* c) { c->mutable_options()->set_max_modes(-1); }},
      {"config.session_id", [](v1::SessionConfig* c) { c->set_session_id("a/b"); }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.field);
    v1::SessionConfig config = Config({Prompt(0)});
    c.spoil(&config);
    const GroundRun run = RunGround(stub(), config, {(*frames_)[0]});
    EXPECT_EQ(run.status.error_code(), c.code) << run.status.error_message();
    EXPECT_TRUE(absl::StartsWith(run.status.error_message(), c.field + ":"))
        << run.status.error_message();
    ASSERT_FALSE(run.events.empty());
    EXPECT_TRUE(run.events.back().has_error());
    EXPECT_TRUE(run.events.back().error().fatal());
    EXPECT_EQ(run.events.back().error().field(), c.field);
  }
  // A frame before the config.
  {
    grpc::ClientContext context;
    auto stream = stub().Ground(&context);
    v1::GroundRequest request;
    *request.mutable_frame() = (*frames_)[0];
    stream->Write(request);
    stream->WritesDone();
    v1::GroundEvent event;
    while (stream->Read(&event)) {
    }
    const grpc::Status status = stream->Finish();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_TRUE(absl::StartsWith(status.error_message(), "config:")) << status.error_message();
  }
  // A session id in use.
  {
    v1::SessionConfig config = Config({Prompt(0)});
    config.set_session_id("taken");
    ASSERT_TRUE(RunGround(stub(), config, {(*frames_)[0]}).status.ok());
    const GroundRun again = RunGround(stub(), config, {(*frames_)[0]});
    EXPECT_EQ(again.status.error_code(), grpc::StatusCode::ALREADY_EXISTS);
    EXPECT_TRUE(absl::StartsWith(again.status.error_message(), "config.session_id:"));
  }
  other.join();
  ASSERT_TRUE(good->status.ok()) << good->status.error_message();
  EXPECT_EQ(good->result().value().frames_used(), 4);
}

TEST_F(GroundingServerTest, UnaryCallsNameTheFieldOfBadRequests) {
  auto expect = [](const grpc::Status& status, grpc::StatusCode code, const std::string& field) {
    EXPECT_EQ(status.error_code(), code) << status.error_message();
    EXPECT_TRUE(absl::StartsWith(status.error_message(), field + ":")) << status.error_message();
  };
  {
    grpc::ClientContext context;
    v1::GetResultRequest request;
    request.set_session_id("nobody");
    v1::GroundingResult response;
    expect(stub().GetResult(&context, request, &response), grpc::StatusCode::NOT_FOUND,
           "session_id");
  }
  {
    grpc::ClientContext context;
    v1::CancelSessionRequest request;
    request.set_session_id("nobody");
    v1::CancelSessionResponse response;
    expect(stub().CancelSession(&context, request, &response), grpc::StatusCode::NOT_FOUND,
           "session_id");
  }
  {
    grpc::ClientContext context;
    v1::ExportSessionRequest request;
    request.set_session_id("nobody");
    auto reader = stub().ExportSession(&context, request);
    v1::DatasetFileChunk chunk;
    EXPECT_FALSE(reader->Read(&chunk));
    expect(reader->Finish(), grpc::StatusCode::NOT_FOUND, "session_id");
  }
  const GroundRun run = RunGround(stub(), Config({Prompt(0)}), {(*frames_)[0]});
  ASSERT_TRUE(run.status.ok());
  for (const auto& [prompt, field, code] :
       std::vector<std::tuple<std::string, std::string, grpc::StatusCode>>{
           {"", "prompt", grpc::StatusCode::INVALID_ARGUMENT},
           {std::string(10240, 'x'), "prompt", grpc::StatusCode::INVALID_ARGUMENT}}) {
    grpc::ClientContext context;
    v1::AddPromptRequest request;
    request.set_session_id(run.session_id());
    request.set_prompt(prompt);
    v1::AddPromptResponse response;
    expect(stub().AddPrompt(&context, request, &response), code, field);
  }
  {
    grpc::ClientContext context;
    v1::AddPromptRequest request;
    request.set_session_id("nobody");
    request.set_prompt(Prompt(1));
    v1::AddPromptResponse response;
    expect(stub().AddPrompt(&context, request, &response), grpc::StatusCode::NOT_FOUND,
           "session_id");
  }
}

TEST_F(GroundingServerTest, AClientThatDisconnectsFreesItsSession) {
  grpc::ClientContext context;
  auto stream = stub().Ground(&context);
  v1::GroundRequest request;
  *request.mutable_config() = Config({Prompt(0)});
  ASSERT_TRUE(stream->Write(request));
  v1::GroundEvent started;
  ASSERT_TRUE(stream->Read(&started));
  ASSERT_TRUE(started.has_started());
  *request.mutable_frame() = (*frames_)[0];
  ASSERT_TRUE(stream->Write(request));
  const std::vector<std::string> ids = SessionIds();
  EXPECT_NE(std::find(ids.begin(), ids.end(), started.session_id()), ids.end());
  context.TryCancel();
  stream->Finish();
  EXPECT_TRUE(Freed(started.session_id()));
}

TEST_F(GroundingServerTest, CancelSessionEndsTheStreamWithCancelled) {
  grpc::ClientContext context;
  auto stream = stub().Ground(&context);
  v1::GroundRequest request;
  *request.mutable_config() = Config({Prompt(0)});
  ASSERT_TRUE(stream->Write(request));
  v1::GroundEvent event;
  ASSERT_TRUE(stream->Read(&event));
  const std::string id = event.started().session_id();
  *request.mutable_frame() = (*frames_)[0];
  ASSERT_TRUE(stream->Write(request));

  grpc::ClientContext cancel_context;
  v1::CancelSessionRequest cancel;
  cancel.set_session_id(id);
  v1::CancelSessionResponse response;
  ASSERT_TRUE(stub().CancelSession(&cancel_context, cancel, &response).ok());
  EXPECT_EQ(response.state(), v1::SESSION_STATE_CAPTURING);
  bool fatal = false;
  while (stream->Read(&event)) {
    if (event.has_error() && event.error().fatal()) {
      fatal = true;
      EXPECT_EQ(event.error().code(), grpc::StatusCode::CANCELLED);
    }
  }
  EXPECT_TRUE(fatal);
  EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::CANCELLED);
  EXPECT_TRUE(Freed(id));
}

TEST_F(GroundingServerTest, AStreamPastItsDeadlineEndsAndFreesItsSession) {
  const GroundRun run =
      RunGround(stub(), Config({Prompt(0)}), {(*frames_)[0]}, {.send_end = false, .deadline_s = 1});
  EXPECT_EQ(run.status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  ASSERT_FALSE(run.session_id().empty());
  EXPECT_TRUE(Freed(run.session_id()));
}

TEST_F(GroundingServerTest, ServesTheHealthService) {
  // grpc.health.v1.Health/Check with an empty request (Debian ships no generated health stubs):
  // the reply 08 01 is status SERVING.
  grpc::GenericStub generic(stack_->channel());
  grpc::ClientContext context;
  grpc::Slice empty("");  // a ByteBuffer without a slice is not a message
  grpc::ByteBuffer request(&empty, 1), reply;
  std::promise<grpc::Status> done;
  generic.UnaryCall(&context, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request, &reply,
                    [&done](grpc::Status s) { done.set_value(s); });
  const grpc::Status status = done.get_future().get();
  ASSERT_TRUE(status.ok()) << status.error_message();
  std::vector<grpc::Slice> slices;
  ASSERT_TRUE(reply.Dump(&slices).ok());
  ASSERT_EQ(slices.size(), 1u);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(slices[0].begin()), slices[0].size()),
            std::string("\x08\x01", 2));
}

TEST(ServerConfigTest, DefaultsAndErrorsThatNameTheField) {
  v1::GroundingServerConfig config;
  absl::StatusOr<ServerSetup> setup = MakeServerSetup(config);
  ASSERT_TRUE(setup.ok()) << setup.status();
  EXPECT_EQ(setup->server.listen, "0.0.0.0:50051");
  EXPECT_EQ(setup->pointing_proxy, "127.0.0.1:50061");
  EXPECT_EQ(setup->server.max_message_bytes, 8 << 20);
  EXPECT_EQ(setup->server.limits.max_image_width, 1280);
  EXPECT_EQ(setup->server.store.session_ttl, absl::Seconds(600));
  config.set_max_frames(-2);
  EXPECT_TRUE(absl::StartsWith(MakeServerSetup(config).status().message(), "max_frames:"));
  config.clear_max_frames();
  // Positive, but a zero Duration: it would time every pointing call out at once.
  config.set_pointing_timeout_s(1e-300);
  EXPECT_TRUE(absl::StartsWith(MakeServerSetup(config).status().message(), "pointing_timeout_s:"));
  config.clear_pointing_timeout_s();
  config.set_session_ttl_s(1e-12);
  EXPECT_TRUE(absl::StartsWith(MakeServerSetup(config).status().message(), "session_ttl_s:"));
  config.clear_session_ttl_s();
  config.set_device("tpu");
  EXPECT_TRUE(absl::StartsWith(MakeServerSetup(config).status().message(), "device:"));
  const std::filesystem::path path = std::filesystem::temp_directory_path() / "p2a_server.json";
  std::ofstream(path) << R"({"pointingProxy": "gpu1:50061", "maxSessions": 3})";
  const v1::GroundingServerConfig read = ReadServerConfigFile(path).value();
  EXPECT_EQ(read.pointing_proxy(), "gpu1:50061");
  EXPECT_EQ(read.max_sessions(), 3);
  std::ofstream(path) << R"({"maxSession": 3})";
  EXPECT_EQ(ReadServerConfigFile(path).status().code(), absl::StatusCode::kInvalidArgument);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace p2a::server
