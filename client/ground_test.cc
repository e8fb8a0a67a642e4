// The client library and `p2a ground` against the pointing proxy (oracle MLLM) and the grounding
// server on loopback, on a simulated scan rendered to a nerfstudio data set folder: the answer
// lands on the prompt's part, the files written read back, errors name what is wrong, and an
// agent served in-process is driven by `p2a ground --agent`.
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "absl/strings/match.h"
#include "absl/strings/str_format.h"
#include "client/cli/ground_command.h"
#include "client/cli/ground_outputs.h"
#include "client/cli/progress.h"
#include "client/lib/ground_capture.h"
#include "common/geometry/scan_planner.h"
#include "common/io/nerfstudio.h"
#include "common/io/ply.h"
#include "robot_agent/agent.h"
#include "robot_agent/agent_service.h"
#include "robot_agent/arm/sim_arm.h"
#include "robot_agent/camera/sim_camera.h"
#include "server/testing/loopback_stack.h"
#include "sim/ground_truth.h"
#include "sim/renderer.h"
#include "sim/scenario.h"

namespace p2a::client {
namespace {

namespace v1 = point2act::v1;
namespace fs = std::filesystem;

constexpr char kScenario[] = "breakfast_table";
constexpr char kPrompt[] = "the handle of the red mug";

struct CliRun {
  int code = 0;
  std::string out, err;
};

// `p2a ground ARGS` in this process, with what it printed.
CliRun P2aGround(const std::vector<std::string>& args) {
  CliRun run;
  ::testing::internal::CaptureStdout();
  ::testing::internal::CaptureStderr();
  run.code = cli::RunGroundCommand(args);
  run.out = ::testing::internal::GetCapturedStdout();
  run.err = ::testing::internal::GetCapturedStderr();
  return run;
}

std::string ReadFile(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

class ClientTest : public ::testing::Test {
 protected:
  // One stack and one rendered scan for all tests: rendering and starting take seconds.
  static void SetUpTestSuite() {
    absl::StatusOr<sim::Scenario> scenario = sim::LoadBuiltinScenario(kScenario);
    ASSERT_TRUE(scenario.ok()) << scenario.status();
    scenario_ = new sim::Scenario(*std::move(scenario));
    server::testing::LoopbackOptions options;
    options.oracle.latency_s = 0.05;
    absl::StatusOr<std::unique_ptr<server::testing::LoopbackStack>> stack =
        server::testing::LoopbackStack::Start(std::move(options));
    ASSERT_TRUE(stack.ok()) << stack.status();
    stack_ = stack->release();

    const PinholeCamera camera = *D435iColorCamera(640, 360);
    ScanOptions scan = ScanOptionsForWorkspace(scenario_->scene.workspace_W().min(),
                                               scenario_->scene.workspace_W().max());
    absl::StatusOr<std::vector<CameraPose>> poses = PlanScan(scan);
    ASSERT_TRUE(poses.ok()) << poses.status();
    frames_ = new std::vector<PosedFrame>;
    labels_ = new std::vector<cv::Mat>;
    for (size_t i = 0; i < poses->size(); ++i) {
      absl::StatusOr<sim::RenderedView> view = sim::Render(scenario_->scene, camera, (*poses)[i]);
      ASSERT_TRUE(view.ok()) << view.status();
      frames_->push_back({absl::StrFormat("frame_%04d", i), view->color, view->depth, camera,
                          (*poses)[i], 0.5 * i});
      labels_->push_back(view->labels);
    }
    // The folder as `p2a-sim render` writes it, with the scenario beside the frames.
    dir_ = new fs::path(fs::temp_directory_path() /
                        absl::StrFormat("p2a_client_test_%d", static_cast<int>(getpid())));
    fs::remove_all(*dir_);
    ASSERT_TRUE(WriteNerfstudioDataset(*frames_, *dir_ / "scan").ok());
    std::ofstream(*dir_ / "scan" / "scenario.json") << sim::ScenarioToJson(*scenario_);
  }

  static void TearDownTestSuite() {
    if (dir_) fs::remove_all(*dir_);
    delete stack_;
    delete scenario_;
    delete frames_;
    delete labels_;
    delete dir_;
  }

  static std::string ServerAddress() {
    return absl::StrFormat("127.0.0.1:%d", stack_->server().port());
  }

  static double DistanceToTarget(const v1::Vec3& p) {
    const auto prompt = std::find_if(scenario_->prompts.begin(), scenario_->prompts.end(),
                                     [](const sim::Prompt& q) { return q.text == kPrompt; });
    double distance = INFINITY;
    for (int label : prompt->target_labels) {
      distance =
          std::min(distance, sim::DistanceToPart(scenario_->scene, label, {p.x(), p.y(), p.z()}));
    }
    return distance;
  }

  static std::vector<int> TargetLabels() {
    for (const sim::Prompt& q : scenario_->prompts) {
      if (q.text == kPrompt) return q.target_labels;
    }
    return {};
  }

  static inline sim::Scenario* scenario_ = nullptr;
  static inline server::testing::LoopbackStack* stack_ = nullptr;
  static inline std::vector<PosedFrame>* frames_ = nullptr;
  static inline std::vector<cv::Mat>* labels_ = nullptr;
  static inline fs::path* dir_ = nullptr;
};

v1::SessionConfig Config(const sim::Scenario& scenario) {
  v1::SessionConfig config;
  config.add_prompts(kPrompt);
  config.set_mode(v1::GROUNDING_MODE_RGBD);
  const Eigen::AlignedBox3d& box = scenario.scene.workspace_W();
  v1::Workspace* w = config.mutable_workspace();
  w->mutable_min()->set_x(box.min().x());
  w->mutable_min()->set_y(box.min().y());
  w->mutable_min()->set_z(box.min().z());
  w->mutable_max()->set_x(box.max().x());
  w->mutable_max()->set_y(box.max().y());
  w->mutable_max()->set_z(box.max().z());
  config.set_simulated_scene(scenario.name());
  config.mutable_options()->set_stream_point_cloud(true);
  return config;
}

TEST_F(ClientTest, LibraryGroundsADataSetFolderWithOneCallbackPerEvent) {
  absl::StatusOr<Dataset> dataset = Dataset::Open(*dir_ / "scan");
  ASSERT_TRUE(dataset.ok()) << dataset.status();
  std::vector<v1::GroundEvent> events;
  std::vector<int> sent;
  CaptureOptions options;
  options.on_frame_sent = [&](int i) { sent.push_back(i); };
  absl::StatusOr<GroundedCapture> grounded = GroundDataset(
      stack_->channel(), Config(*scenario_), *dataset,
      [&](const v1::GroundEvent& e) { events.push_back(e); }, options);
  ASSERT_TRUE(grounded.ok()) << grounded.status();

  EXPECT_EQ(grounded->frames_sent, 10);
  EXPECT_EQ(sent.size(), 10u);
  ASSERT_FALSE(events.empty());
  EXPECT_TRUE(events.front().has_started());
  EXPECT_TRUE(events.back().has_result());
  int accepted = 0;
  for (const v1::GroundEvent& e : events) accepted += e.has_frame_accepted();
  EXPECT_EQ(accepted, 10);
  EXPECT_EQ(grounded->points.size(), 10u);  // one answer per frame and prompt
  EXPECT_TRUE(grounded->frame_errors.empty());
  ASSERT_TRUE(grounded->cloud.has_value());
  EXPECT_GT(grounded->cloud_points, 1000);
  EXPECT_EQ(static_cast<int64_t>(grounded->cloud->size()), grounded->cloud_points);
  EXPECT_TRUE(grounded->cloud->channels.contains("relevancy_0"));

  const v1::GroundingResult& result = grounded->result;
  EXPECT_EQ(result.frames_used(), 10);
  ASSERT_EQ(result.prompts_size(), 1);
  ASSERT_FALSE(result.prompts(0).modes().empty());
  EXPECT_LT(DistanceToTarget(result.prompts(0).modes(0).p_w()), 0.01);
  ASSERT_GT(result.grasps_size(), 0);
  EXPECT_LT(DistanceToTarget(result.grasps(0).x_wg().translation()), 0.01);
}

TEST_F(ClientTest, ProjectedAnswerFallsOnTheTargetPartInTheViews) {
  absl::StatusOr<GroundedCapture> grounded =
      GroundFrames(stack_->channel(), Config(*scenario_), *frames_, nullptr);
  ASSERT_TRUE(grounded.ok()) << grounded.status();
  ASSERT_FALSE(grounded->result.prompts(0).modes().empty());
  const v1::Vec3& a = grounded->result.prompts(0).modes(0).p_w();
  const std::vector<int> targets = TargetLabels();
  int visible = 0, on_target = 0;
  for (size_t i = 0; i < frames_->size(); ++i) {
    std::optional<cli::Projection> p = cli::ProjectIntoView((*frames_)[i], {a.x(), a.y(), a.z()});
    if (!p || p->hidden) continue;
    ++visible;
    // Within 3 px of a target pixel: the answer sits inside a thin part, near its silhouette.
    bool hit = false;
    for (int dv = -3; dv <= 3 && !hit; ++dv) {
      for (int du = -3; du <= 3 && !hit; ++du) {
        const int u = std::clamp(static_cast<int>(p->pixel.x()) + du, 0, 639);
        const int v = std::clamp(static_cast<int>(p->pixel.y()) + dv, 0, 359);
        const int label = (*labels_)[i].at<uint16_t>(v, u);
        hit = std::find(targets.begin(), targets.end(), label) != targets.end();
      }
    }
    on_target += hit;
  }
  EXPECT_GE(visible, 5);
  EXPECT_GE(on_target, visible * 8 / 10) << on_target << " of " << visible << " views";
}

TEST_F(ClientTest, LibraryRefusesFramesWithoutDepthInRgbdModeBeforeConnecting) {
  std::vector<PosedFrame> frames = {(*frames_)[0], (*frames_)[1]};
  frames[1].depth = cv::Mat();
  absl::StatusOr<GroundedCapture> grounded =
      GroundFrames(stack_->channel(), Config(*scenario_), frames, nullptr);
  EXPECT_EQ(grounded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(grounded.status().message().find("frames[1]"), std::string::npos) << grounded.status();
}

// The server cannot parse a message holding such a string, and once said only "the stream
// ended before a SessionConfig".
TEST_F(ClientTest, LibraryRefusesAPromptThatIsNotUtf8NamingIt) {
  v1::SessionConfig config = Config(*scenario_);
  config.add_prompts("the caf\xE9 mug");
  absl::StatusOr<GroundedCapture> grounded =
      GroundFrames(stack_->channel(), config, *frames_, nullptr);
  EXPECT_EQ(grounded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(
      grounded.status().message(),
      absl::StrFormat("config.prompts[%d]: not valid UTF-8 (byte 0xE9", config.prompts_size() - 1)))
      << grounded.status();
}

TEST_F(ClientTest, CliGroundsADataSetAndWritesResultCloudAndContactSheet) {
  const fs::path out = *dir_ / "out";
  const CliRun run = P2aGround({"--server", ServerAddress(), "--dataset", (*dir_ / "scan").string(),
                                "--prompt", kPrompt, "--out", out.string(), "--progress", "lines"});
  ASSERT_EQ(run.code, 0) << run.err;
  // Progress in plain lines (stderr is not a terminal here), the ranked grasps on stdout.
  EXPECT_NE(run.err.find("simulated scene 'breakfast_table'"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("accepted (10/10)"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("MLLM frame 9, prompt 0"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("field: fusion 10/10 frames"), std::string::npos) << run.err;
  EXPECT_NE(run.out.find("rank  quality  relevancy"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find(absl::StrFormat("prompt 0 \"%s\"", kPrompt)), std::string::npos);

  v1::GroundingResult result;
  ASSERT_TRUE(
      google::protobuf::util::JsonStringToMessage(ReadFile(out / "result.json"), &result).ok());
  ASSERT_GT(result.grasps_size(), 0);
  ASSERT_FALSE(result.prompts(0).modes().empty());
  EXPECT_LT(DistanceToTarget(result.prompts(0).modes(0).p_w()), 0.01);
  EXPECT_NE(ReadFile(out / "result.json").find("\"X_WG\""), std::string::npos);
  // The printed best grasp says whether it holds the answer, as result.json does.
  const size_t row = run.out.find("\n     1 ");
  ASSERT_NE(row, std::string::npos) << run.out;
  const std::string line = run.out.substr(row + 1, run.out.find('\n', row + 1) - row - 1);
  const bool holds = result.grasps(result.prompts(0).grasp_indices(0)).holds_answer();
  EXPECT_TRUE(absl::EndsWith(line, holds ? "  yes" : "  -")) << line;

  absl::StatusOr<PointCloud> cloud = ReadPly(out / "cloud.ply");
  ASSERT_TRUE(cloud.ok()) << cloud.status();
  // As many points as the server's PointCloudReady said.
  EXPECT_NE(run.err.find(absl::StrFormat("point cloud of %d points", cloud->size())),
            std::string::npos)
      << run.err;
  EXPECT_EQ(cloud->colors_rgb.size(), cloud->size());
  EXPECT_EQ(cloud->channels.at("relevancy_0").size(), cloud->size());

  const cv::Mat sheet = cv::imread((out / "contact_sheet.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(sheet.empty());
  EXPECT_EQ(sheet.cols, 260 + 10 * 240);  // the prompt's text, then ten views
  EXPECT_EQ(sheet.rows, 24 + 135);
}

TEST_F(ClientTest, CliSingleViewModeWritesNoCloud) {
  const fs::path out = *dir_ / "out_single";
  const CliRun run =
      P2aGround({"--server", ServerAddress(), "--dataset", (*dir_ / "scan").string(), "--prompt",
                 kPrompt, "--mode", "single-view", "--out", out.string(), "--progress", "bars"});
  ASSERT_EQ(run.code, 0) << run.err;
  EXPECT_NE(run.err.find("single-view mode: no field"), std::string::npos) << run.err;
  v1::GroundingResult result;
  ASSERT_TRUE(
      google::protobuf::util::JsonStringToMessage(ReadFile(out / "result.json"), &result).ok());
  EXPECT_EQ(result.mode(), v1::GROUNDING_MODE_SINGLE_VIEW);
  EXPECT_FALSE(fs::exists(out / "cloud.ply"));
  EXPECT_TRUE(fs::exists(out / "contact_sheet.png"));
}

// A list of servers (here the one server twice, so the test needs no second one; faults_test
// balances over two): the session runs, and the CLI says which server keeps it.
TEST_F(ClientTest, CliTakesAListOfServersAndSaysWhichOneKeepsTheSession) {
  const std::string servers = ServerAddress() + "," + ServerAddress();
  CliRun run = P2aGround({"--server", servers, "--dataset", (*dir_ / "scan").string(), "--prompt",
                          kPrompt, "--out", (*dir_ / "out_list").string(), "--progress", "lines"});
  ASSERT_EQ(run.code, 0) << run.err;
  EXPECT_NE(run.out.find("is kept on server " + ServerAddress()), std::string::npos) << run.out;
  run =
      P2aGround({"--server", ServerAddress() + ",127.0.0.1", "--dataset", (*dir_ / "scan").string(),
                 "--prompt", kPrompt, "--out", (*dir_ / "out_list").string()});
  EXPECT_EQ(run.code, 1);
  EXPECT_NE(run.err.find("--server: entry 1 \"127.0.0.1\""), std::string::npos) << run.err;
}

TEST_F(ClientTest, CliErrorsNameWhatIsWrongAndExitNonZero) {
  const std::string scan = (*dir_ / "scan").string();
  const std::string out = (*dir_ / "out_errors").string();

  CliRun run = P2aGround({"--server", ServerAddress(), "--dataset", "/no/such/folder", "--prompt",
                          kPrompt, "--out", out});
  EXPECT_EQ(run.code, 1);
  EXPECT_NE(run.err.find("/no/such/folder"), std::string::npos) << run.err;

  run = P2aGround({"--server", "127.0.0.1:1", "--dataset", scan, "--prompt", kPrompt, "--out", out,
                   "--connect-timeout", "0.5"});
  EXPECT_EQ(run.code, 1);
  EXPECT_NE(run.err.find("server 127.0.0.1:1: grounding server not reachable within 0.5 s"),
            std::string::npos)
      << run.err;

  run = P2aGround({"--server", ServerAddress(), "--dataset", scan, "--out", out});
  EXPECT_EQ(run.code, 1);
  EXPECT_NE(run.err.find("--prompt is required"), std::string::npos) << run.err;

  run = P2aGround({"--dataset", scan, "--prompt", kPrompt});
  EXPECT_EQ(run.code, 2);
  EXPECT_NE(run.err.find("--server"), std::string::npos) << run.err;

  run = P2aGround({"--server", ServerAddress(), "--dataset", scan, "--prompt", kPrompt,
                   "--workspace", "0,0,0,1,1", "--out", out});
  EXPECT_EQ(run.code, 1);
  EXPECT_NE(run.err.find("--workspace: '0,0,0,1,1'"), std::string::npos) << run.err;

  // The server's own refusal comes back with the field it names.
  run = P2aGround({"--server", ServerAddress(), "--dataset", scan, "--prompt", kPrompt,
                   "--voxel-size", "0.0001", "--out", out, "--progress", "off"});
  EXPECT_EQ(run.code, 1);
  EXPECT_NE(run.err.find("config.options.voxel_size_m"), std::string::npos) << run.err;

  // A folder without scenario.json needs the workspace.
  const fs::path bare = *dir_ / "bare";
  ASSERT_TRUE(WriteNerfstudioDataset({(*frames_)[0]}, bare).ok());
  run = P2aGround(
      {"--server", ServerAddress(), "--dataset", bare.string(), "--prompt", kPrompt, "--out", out});
  EXPECT_EQ(run.code, 1);
  EXPECT_NE(run.err.find("--workspace is required for " + bare.string()), std::string::npos)
      << run.err;
}

TEST_F(ClientTest, CliDrivesAnAgentsTask) {
  agent::SimArmOptions arm_options;
  arm_options.time_scale = 0;
  agent::SimArm arm(arm_options);
  const RigidTransform X_FC = agent::DefaultHandEye();
  const PinholeCamera camera = *D435iColorCamera(640, 360);
  agent::SimCamera sim_camera(&scenario_->scene, camera,
                              [&]() -> absl::StatusOr<CameraPose> {
                                return CameraPose::FromWorldFromCamera(*arm.FlangePose() * X_FC);
                              },
                              {});
  agent::RobotAgent robot(&sim_camera, &arm, X_FC, stack_->channel());
  agent::TaskSpec defaults;
  defaults.config = Config(*scenario_);
  absl::StatusOr<std::unique_ptr<agent::AgentServer>> served =
      agent::AgentServer::Start("127.0.0.1:0", &robot, defaults);
  ASSERT_TRUE(served.ok()) << served.status();

  const fs::path out = *dir_ / "out_agent";
  const CliRun run =
      P2aGround({"--agent", absl::StrFormat("127.0.0.1:%d", (*served)->port()), "--prompt", kPrompt,
                 "--ground-only", "--out", out.string(), "--progress", "lines"});
  ASSERT_EQ(run.code, 0) << run.err;
  EXPECT_NE(run.err.find("agent: scan"), std::string::npos) << run.err;
  EXPECT_NE(run.out.find("agent: 10 frames sent"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("nothing executed (--ground-only)"), std::string::npos) << run.out;
  v1::GroundingResult result;
  ASSERT_TRUE(
      google::protobuf::util::JsonStringToMessage(ReadFile(out / "result.json"), &result).ok());
  ASSERT_FALSE(result.prompts(0).modes().empty());
  EXPECT_LT(DistanceToTarget(result.prompts(0).modes(0).p_w()), 0.01);
  absl::StatusOr<PointCloud> cloud = ReadPly(out / "cloud.ply");
  ASSERT_TRUE(cloud.ok()) << cloud.status();
  EXPECT_GT(cloud->size(), 1000u);

  // Unreachable agent: the address and the reason.
  const CliRun down = P2aGround({"--agent", "127.0.0.1:1", "--prompt", kPrompt, "--out",
                                 out.string(), "--connect-timeout", "0.5"});
  EXPECT_EQ(down.code, 1);
  EXPECT_NE(down.err.find("agent 127.0.0.1:1: agent not reachable"), std::string::npos) << down.err;
}

// Bars on a terminal: a refused frame and a failed MLLM call are told apart, and the bars end
// full.
TEST(GroundProgressTest, BarsCountRefusedFramesAndFailedAnswers) {
  std::FILE* file = std::tmpfile();
  ASSERT_NE(file, nullptr);
  cli::GroundProgress progress(cli::ProgressStyle::kBars, file, 3, 1, true);
  auto event = [](auto fill) {
    v1::GroundEvent e;
    fill(&e);
    return e;
  };
  for (int i = 0; i < 3; ++i) progress.FrameSent(i);
  progress.Event(
      event([](v1::GroundEvent* e) { e->mutable_frame_accepted()->set_frame_index(0); }));
  progress.Event(
      event([](v1::GroundEvent* e) { e->mutable_frame_accepted()->set_frame_index(2); }));
  progress.Event(event([](v1::GroundEvent* e) {  // frame 1 was never accepted: refused
    e->mutable_error()->set_frame_index(1);
    e->mutable_error()->set_message("frame.color: not an image");
  }));
  progress.Event(event([](v1::GroundEvent* e) {  // frame 2 was accepted: its MLLM call failed
    e->mutable_error()->set_frame_index(2);
    e->mutable_error()->set_message("pointing prompt 0: UNAVAILABLE");
  }));
  progress.Event(event([](v1::GroundEvent* e) {
    e->mutable_points()->set_frame_index(0);
    e->mutable_points()->add_points();
  }));
  progress.Event(event([](v1::GroundEvent* e) {
    e->mutable_progress()->set_stage("fusion");
    e->mutable_progress()->set_frames_integrated(2);
  }));
  progress.Finish();
  std::fflush(file);
  std::rewind(file);
  std::string text(1 << 16, '\0');
  text.resize(std::fread(text.data(), 1, text.size(), file));
  std::fclose(file);
  // The last drawing of the bars, after the last cursor move up over them.
  const std::string last = text.substr(text.rfind("\033[3A"));
  EXPECT_NE(last.find("3/3 sent, 2 accepted, 1 refused"), std::string::npos) << last;
  EXPECT_NE(last.find("[########################]   1/2 answers, 1 failed"), std::string::npos)
      << last;
  EXPECT_NE(last.find("fusion 2/2 frames"), std::string::npos) << last;
  EXPECT_NE(text.find("server warning: frame.color: not an image"), std::string::npos);
}

}  // namespace
}  // namespace p2a::client
