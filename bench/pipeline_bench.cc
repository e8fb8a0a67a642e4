// Pipeline benchmark: the proxy (oracle MLLM with a real MLLM's latency) and the grounding server
// in-process on loopback, and a client streaming a rendered scan at a wrist camera's pace. It
// reports the time from the end of capture to the result (RGB-D), beside the sequential time of
// the same work (every MLLM call after the capture, one at a time, then decoding and fusion), and
// how long adding a prompt to the finished session takes.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "bench/bench_util.h"
#include "bench/benchmarks.h"
#include "bench/sim_scan.h"
#include "bench/world_options.h"
#include "common/io/image_codec.h"
#include "common/pointing/relevancy_mask.h"
#include "point2act/v1/pointing.grpc.pb.h"
#include "proto/api_convert.h"
#include "server/field/tsdf/rgbd_field.h"
#include "server/pipeline/generator_grasp_planner.h"
#include "server/testing/loopback_stack.h"

namespace p2a::bench {
namespace {

namespace v1 = point2act::v1;
using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// The same work with nothing overlapped: after the capture, each view's MLLM call in turn (past
// the proxy's cache), then decoding, fusion, extraction, the answer and the grasps. Seconds from
// the end of capture to the grasps.
absl::StatusOr<double> Sequential(const sim::Scenario& scenario, const v1::SessionConfig& config,
                                  const std::vector<v1::Frame>& frames, int proxy_port) {
  auto stub = v1::Pointing::NewStub(grpc::CreateChannel(absl::StrFormat("127.0.0.1:%d", proxy_port),
                                                        grpc::InsecureChannelCredentials()));
  const Clock::time_point start = Clock::now();
  std::vector<std::vector<Eigen::Vector2d>> answers;
  for (const v1::Frame& f : frames) {
    v1::PointRequest request;
    request.set_image(f.color());
    request.set_prompt(config.prompts(0));
    *request.mutable_x_wc() = f.x_wc();
    *request.mutable_intrinsics() = f.intrinsics();
    request.set_simulated_scene(config.simulated_scene());
    request.set_skip_cache(true);
    v1::PointResponse response;
    grpc::ClientContext context;
    const grpc::Status status = stub->Point(&context, request, &response);
    if (!status.ok()) return absl::UnavailableError(status.error_message());
    answers.emplace_back();
    for (const v1::ImagePoint& p : response.points()) answers.back().emplace_back(p.x(), p.y());
  }
  RgbdFieldOptions options;
  options.voxel_size_m = config.options().voxel_size_m();
  absl::StatusOr<std::unique_ptr<RgbdField>> field =
      RgbdField::Create(scenario.scene.workspace_W(), 1, options);
  if (!field.ok()) return field.status();
  std::vector<ViewAnswer> views;
  for (size_t i = 0; i < frames.size(); ++i) {
    PosedFrame frame;
    absl::StatusOr<cv::Mat> color = DecodeColor(frames[i].color());
    absl::StatusOr<cv::Mat> depth = DecodeDepthPng(frames[i].depth().png(), 1e-3);
    absl::StatusOr<RigidTransform> X_WC = RigidTransformFromProto(frames[i].x_wc(), "X_WC");
    absl::StatusOr<PinholeCamera> camera = CameraFromProto(frames[i].intrinsics(), "intrinsics");
    for (const absl::Status& st :
         {color.status(), depth.status(), X_WC.status(), camera.status()}) {
      if (!st.ok()) return st;
    }
    frame.color = *color;
    frame.depth = *depth;
    frame.camera = *camera;
    frame.pose = CameraPose::FromWorldFromCamera(*X_WC);
    absl::StatusOr<int> index = (*field)->AddFrame(frame);
    if (!index.ok()) return index.status();
    const std::vector<float> mask =
        RelevancyMask(answers[i], camera->width(), camera->height(), MaskSigmaPx(camera->width()));
    if (absl::Status st = (*field)->AddMask(*index, 0, mask); !st.ok()) return st;
    views.push_back({frame.camera, frame.pose, frame.depth, answers[i]});
  }
  absl::StatusOr<PointCloud> cloud = (*field)->ExtractCloud();
  if (!cloud.ok()) return cloud.status();
  absl::StatusOr<FieldAnswer> answer = FindAnswer(*cloud, RelevancyChannelName(0), {}, views);
  if (!answer.ok()) return answer.status();
  server::GraspQuery query;
  query.cloud_W = &*cloud;
  query.relevancy_channel = RelevancyChannelName(0);
  query.workspace_W = scenario.scene.workspace_W();
  for (const ViewAnswer& view : views) query.viewpoints_W.push_back(view.pose.position_W());
  absl::StatusOr<server::GraspPlan> plan = server::MakeGeneratorGraspPlanner()->Plan(query);
  if (!plan.ok()) return plan.status();
  return SecondsSince(start);
}

}  // namespace

int RunPipelineBench(const std::vector<std::string>& args) {
  ArgParser parser("p2a-bench pipeline [options]",
                   "Streams a rendered scan to the grounding server (in-process, with the oracle "
                   "MLLM behind the pointing proxy) at a camera's pace, and reports the time from "
                   "the end of capture to the result (RGB-D), the sequential time of the same "
                   "work, and the time to add a prompt to the finished session.");
  parser.AddOption("scenario", "a scenario of the library by name, or a scenario JSON file",
                   "office_supplies");
  parser.AddOption("views", "frames streamed", "10");
  parser.AddOption("interval", "seconds between frames", "0.5");
  parser.AddOption("latency", "seconds each MLLM answer takes", "1.5");
  parser.AddOption("voxel", "field voxel size in metres", "0.002");
  parser.AddOption("repeats", "pipelined sessions (the median is reported)", "3");
  parser.AddFlag("no-sequential", "skip the sequential run");
  parser.AddOption("json", "write the results to this JSON file", std::nullopt);
  AddWorldOptions(&parser);
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<int> views = parser.IntOption("views");
  absl::StatusOr<int> repeats = parser.IntOption("repeats");
  absl::StatusOr<double> interval = parser.DoubleOption("interval");
  absl::StatusOr<double> latency = parser.DoubleOption("latency");
  absl::StatusOr<double> voxel = parser.DoubleOption("voxel");
  for (const absl::Status& st :
       {views.status(), repeats.status(), interval.status(), latency.status(), voxel.status()}) {
    if (!st.ok()) return FailWith(st);
  }
  absl::StatusOr<BenchWorld> world = WorldFromArgs(parser, 0);
  if (!world.ok()) return FailWith(world.status());
  absl::StatusOr<sim::Scenario> scenario = world->Scene(*parser.option("scenario"));
  if (!scenario.ok()) return FailWith(scenario.status());
  absl::StatusOr<sim::OracleOptions> oracle = world->Oracle("default");
  if (!oracle.ok()) return FailWith(oracle.status());
  std::printf("%s", world->Describe("default").c_str());
  absl::StatusOr<sim::SimulatedScan> scan = RenderScan(*scenario, *views, world->noise, 0);
  if (!scan.ok()) return FailWith(scan.status());
  std::vector<v1::Frame> frames;
  for (const PosedFrame& f : scan->frames) {
    frames.push_back(server::testing::FrameToProto(f, static_cast<int>(frames.size())));
  }

  server::testing::LoopbackOptions options;
  options.oracle = *oracle;
  options.oracle.latency_s = *latency;
  options.oracle_scenes = {*scenario};
  options.proxy_cache = false;
  // A host that batches: every view of an added prompt is asked at once.
  options.proxy_concurrency = 16;
  absl::StatusOr<std::unique_ptr<server::testing::LoopbackStack>> stack =
      server::testing::LoopbackStack::Start(std::move(options));
  if (!stack.ok()) return FailWith(stack.status());
  v1::SessionConfig config = server::testing::SimConfig(*scenario, {scenario->prompts[0].text},
                                                        scan->frames.front().camera);
  config.mutable_options()->set_voxel_size_m(*voxel);

  std::vector<double> after_capture, server_after_capture, total;
  std::map<std::string, std::vector<double>> stages;
  bool before_next_frame = true;
  std::string session;
  std::printf("%-4s %16s %18s %10s\n", "run", "after_capture_s", "server (stage) s", "total_s");
  for (int r = 0; r < *repeats; ++r) {
    const server::testing::GroundRun run =
        server::testing::RunGround((*stack)->stub(), config, frames,
                                   {.frame_interval_s = *interval, .deadline_s = std::nullopt});
    if (!run.status.ok()) return FailWith(absl::InternalError(run.status.error_message()));
    const std::optional<v1::GroundingResult> result = run.result();
    if (!result) return FailWith(absl::InternalError("the session ended without a result"));
    after_capture.push_back(run.received_s.back() - run.end_sent_s);
    total.push_back(result->total_s());
    for (const v1::StageTiming& t : result->timings()) stages[t.stage()].push_back(t.duration_s());
    server_after_capture.push_back(stages["after_capture"].back());
    // Pipelining: frame k is accepted (its MLLM request has left) before frame k + 1 arrives.
    std::map<int, double> accepted;
    for (const v1::GroundEvent& e : run.events) {
      if (e.has_frame_accepted()) accepted[e.frame_accepted().frame_index()] = e.time_s();
    }
    for (const auto& [k, t] : accepted) before_next_frame &= t < (k + 1) * *interval;
    session = run.session_id();
    std::printf("%-4d %16.3f %18.3f %10.3f\n", r, after_capture.back(), server_after_capture.back(),
                total.back());
  }

  // A prompt added to the last session: new MLLM calls on its views, a relevancy refit.
  v1::AddPromptRequest add;
  add.set_session_id(session);
  add.set_prompt(scenario->prompts[1].text);
  v1::AddPromptResponse added;
  grpc::ClientContext context;
  const Clock::time_point add_start = Clock::now();
  const grpc::Status add_status = (*stack)->stub().AddPrompt(&context, add, &added);
  const double add_prompt_s = SecondsSince(add_start);
  if (!add_status.ok()) return FailWith(absl::InternalError(add_status.error_message()));
  double slowest_mllm = 0;
  for (const v1::FramePoints& p : added.points()) {
    slowest_mllm = std::max(slowest_mllm, p.mllm_latency_s());
  }
  nlohmann::json add_stages;
  for (const v1::StageTiming& t : added.result().timings()) {
    if (t.stage().starts_with("add_prompt_")) add_stages[t.stage()] = t.duration_s();
  }

  absl::StatusOr<double> sequential =
      parser.flag("no-sequential")
          ? absl::StatusOr<double>(NAN)
          : Sequential(*scenario, config, frames, (*stack)->proxy().port());
  if (!sequential.ok()) return FailWith(sequential.status());

  std::printf(
      "after capture: %.3f s (median of %d; server's own stage %.3f s), sequential %.3f s\n",
      Median(after_capture), *repeats, Median(server_after_capture), *sequential);
  std::printf("each frame's MLLM request left before the next frame arrived: %s\n",
              before_next_frame ? "yes" : "NO");
  std::printf("AddPrompt: %.3f s (slowest MLLM answer %.3f s, so %.3f s beside it); server %s\n",
              add_prompt_s, slowest_mllm, add_prompt_s - slowest_mllm, add_stages.dump().c_str());
  std::printf("median stage times:");
  nlohmann::json stage_json;
  for (const auto& [stage, times] : stages) {
    stage_json[stage] = Median(times);
    std::printf(" %s %.3f", stage.c_str(), Median(times));
  }
  std::printf("\npeak memory %.0f MiB\n", PeakRssMib());

  nlohmann::json doc = {{"benchmark", "pipeline"},
                        {"machine", MachineDescription()},
                        {"scenario", scenario->name()},
                        {"views", *views},
                        {"interval_s", *interval},
                        {"mllm_latency_s", *latency},
                        {"voxel_m", *voxel},
                        {"after_capture_s", Median(after_capture)},
                        {"after_capture_runs_s", after_capture},
                        {"server_after_capture_s", Median(server_after_capture)},
                        {"total_s", Median(total)},
                        {"sequential_s", *sequential},
                        {"requests_before_next_frame", before_next_frame},
                        {"add_prompt_s", add_prompt_s},
                        {"add_prompt_beside_mllm_s", add_prompt_s - slowest_mllm},
                        {"add_prompt_stages_s", add_stages},
                        {"stages_s", stage_json},
                        {"peak_rss_mib", PeakRssMib()}};
  if (std::optional<std::string> json = parser.option("json")) {
    if (absl::Status st = WriteText(*json, doc.dump(2) + "\n"); !st.ok()) return FailWith(st);
  }
  return 0;
}

}  // namespace p2a::bench
