#include "client/cli/ground_command.h"

#include <google/protobuf/util/json_util.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "absl/strings/str_format.h"
#include "client/cli/dataset_commands.h"
#include "client/cli/ground_outputs.h"
#include "client/cli/progress.h"
#include "client/lib/agent_client.h"
#include "client/lib/command_line.h"
#include "client/lib/ground_capture.h"
#include "client/lib/grounding_client.h"
#include "common/io/ply.h"
#include "common/util/arg_parser.h"
#include "point2act/v1/agent.pb.h"
#include "point2act/v1/scene.pb.h"

namespace p2a::cli {
namespace {

namespace v1 = point2act::v1;
namespace fs = std::filesystem;

constexpr char kSummary[] =
    "Grounds prompts in a recorded capture on a grounding server (--server, with --dataset), or\n"
    "runs a task on a robot agent (--agent: scan, ground, and grasp unless --ground-only).\n"
    "Progress goes to stderr; the answers and ranked grasps to stdout. Into --out it writes\n"
    "result.json (the GroundingResult as protobuf JSON), cloud.ply (the field's surface coloured\n"
    "by prompt 0's relevancy, one relevancy_<i> property per prompt) and, for data sets,\n"
    "contact_sheet.png (the views with the MLLM's points and the 3D answer projected).\n"
    "A folder written by `p2a-sim render` carries scenario.json, from which the workspace and\n"
    "the simulated scene (for the oracle MLLM) are read unless given.";

void AddOptions(ArgParser* parser) {
  parser->AddOption("server",
                    "grounding server HOST:PORT, a list HOST:PORT,HOST:PORT or dns:///NAME:PORT, "
                    "sessions spread over them (with --dataset)",
                    std::nullopt);
  parser->AddOption("agent", "robot agent HOST:PORT (p2a-agent --serve) instead of --server",
                    std::nullopt);
  parser->AddOption("dataset", "the capture folder to ground (with --server)", std::nullopt);
  parser->AddRepeatedOption("prompt", "what to ground, e.g. \"the handle of the red mug\"; 1 to 8");
  parser->AddOption("mode",
                    "rgbd, rgb or single-view (default: rgbd where the capture has depth, else "
                    "rgb; for an agent its own default)",
                    std::nullopt);
  parser->AddOption("workspace",
                    "the box to reconstruct, in the world frame: xmin,ymin,zmin,xmax,ymax,zmax "
                    "metres (default: from DIR/scenario.json)",
                    std::nullopt);
  parser->AddOption("simulated-scene",
                    "the simulated scene the frames were rendered from, for the oracle MLLM "
                    "(default: from DIR/scenario.json; none for real captures)",
                    std::nullopt);
  parser->AddOption("out", "folder for result.json, cloud.ply and contact_sheet.png", "out/ground");
  parser->AddOption("interval", "seconds between frames, a live scan's pace", "0");
  parser->AddOption("max-frames", "send at most this many frames (after --stride)", std::nullopt);
  parser->AddOption("stride", "send every stride-th frame of the data set", "1");
  AddDatasetOpenOptions(parser);
  parser->AddFlag("jpeg", "send colour as JPEG instead of PNG (smaller, lossy)");
  parser->AddOption("views", "agent: scan views (default: the agent's, 10)", std::nullopt);
  parser->AddFlag("ground-only", "agent: ground but do not execute the grasp");
  client::AddTaskOptions(parser);
  parser->AddOption("max-grasps", "ranked grasps the server returns (default 10)", std::nullopt);
  parser->AddOption("max-modes", "relevant points (modes) per prompt (default 3)", std::nullopt);
  parser->AddOption("voxel-size", "RGB-D field voxel edge, metres (default 0.002)", std::nullopt);
  parser->AddOption("mask-sigma", "MLLM point Gaussian, pixels at 640 wide (default 4)",
                    std::nullopt);
  parser->AddOption("nerf-iterations", "RGB mode: NeRF iterations (default 300)", std::nullopt);
  parser->AddOption("single-view-frame", "single-view mode: the frame whose answer is used (0)",
                    std::nullopt);
  parser->AddOption("pointing-model", "the proxy's MLLM to ask (default: its default)",
                    std::nullopt);
  parser->AddOption("session-id", "a name for the session (letters, digits, - and _)",
                    std::nullopt);
  parser->AddFlag("no-cloud", "do not stream the point cloud (no cloud.ply)");
  parser->AddOption("top", "grasps to print per prompt", "5");
  parser->AddOption("progress", "auto (bars on a terminal, else lines), bars, lines or off",
                    "auto");
  parser->AddOption("cell-width", "contact sheet: thumbnail width in pixels", "240");
  parser->AddOption("sheet-columns", "contact sheet: views per row", "10");
  parser->AddOption("connect-timeout", "seconds to wait for the server or agent", "10");
  parser->AddOption("timeout",
                    "seconds the whole grounding call may take before it ends with "
                    "DEADLINE_EXCEEDED",
                    "600");
  client::AddAccessOptions(parser);
}

// Sets the GroundingOptions the command line gives; the others stay 0 for the server's defaults.
absl::Status ReadGroundingOptions(const ArgParser& parser, v1::GroundingOptions* options) {
  auto int_option = [&](const char* name, auto set) -> absl::Status {
    if (!parser.option(name)) return absl::OkStatus();
    absl::StatusOr<int> v = parser.IntOption(name);
    if (!v.ok()) return v.status();
    if (*v < 0) return absl::InvalidArgumentError(absl::StrFormat("--%s: %d < 0", name, *v));
    set(*v);
    return absl::OkStatus();
  };
  auto double_option = [&](const char* name, auto set) -> absl::Status {
    if (!parser.option(name)) return absl::OkStatus();
    absl::StatusOr<double> v = parser.DoubleOption(name);
    if (!v.ok()) return v.status();
    if (!(*v > 0)) return absl::InvalidArgumentError(absl::StrFormat("--%s: %g <= 0", name, *v));
    set(*v);
    return absl::OkStatus();
  };
  for (absl::Status s : {
           int_option("max-grasps", [&](int v) { options->set_max_grasps(v); }),
           int_option("max-modes", [&](int v) { options->set_max_modes(v); }),
           int_option("nerf-iterations", [&](int v) { options->set_nerf_iterations(v); }),
           int_option("single-view-frame", [&](int v) { options->set_single_view_frame(v); }),
           double_option("voxel-size", [&](double v) { options->set_voxel_size_m(v); }),
           double_option("mask-sigma", [&](double v) { options->set_mask_sigma_px(v); }),
       }) {
    if (!s.ok()) return s;
  }
  if (std::optional<std::string> model = parser.option("pointing-model")) {
    options->set_pointing_model(*model);
  }
  options->set_stream_point_cloud(!parser.flag("no-cloud"));
  return absl::OkStatus();
}

// DIR/scenario.json of a folder that `p2a-sim render` wrote (a point2act.v1.Scenario); nullopt
// for other folders.
absl::StatusOr<std::optional<v1::Scenario>> ReadScenarioFile(const fs::path& dir) {
  const fs::path path = dir / "scenario.json";
  if (!fs::exists(path)) return std::nullopt;
  std::ifstream file(path);
  std::stringstream text;
  text << file.rdbuf();
  v1::Scenario scenario;
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = true;
  if (!file || !google::protobuf::util::JsonStringToMessage(text.str(), &scenario, options).ok()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s is not a point2act.v1.Scenario JSON file", path.string()));
  }
  return scenario;
}

// A view shrunk to the contact sheet's cell: colour, depth and camera alike, so that the sheet
// holds thumbnails, not a high-resolution capture.
absl::StatusOr<PosedFrame> Thumbnail(PosedFrame frame, int width) {
  const int height = std::max(1, width * frame.camera.height() / frame.camera.width());
  absl::StatusOr<PinholeCamera> camera = frame.camera.Rescaled(width, height);
  if (!camera.ok()) return camera.status();
  cv::resize(frame.color, frame.color, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  if (!frame.depth.empty()) {
    cv::resize(frame.depth, frame.depth, cv::Size(width, height), 0, 0, cv::INTER_NEAREST);
  }
  frame.camera = *camera;
  return frame;
}

absl::Status CreateOutDir(const fs::path& out) {
  std::error_code error;
  fs::create_directories(out, error);
  if (error) {
    return absl::PermissionDeniedError(
        absl::StrFormat("--out: cannot create %s: %s", out.string(), error.message()));
  }
  return absl::OkStatus();
}

// result.json and cloud.ply, for both paths; prints what it wrote.
absl::Status WriteResultAndCloud(const fs::path& out, const v1::GroundingResult& result,
                                 const std::optional<PointCloud>& cloud) {
  if (absl::Status s = WriteTextFile(out / "result.json", ResultToJson(result)); !s.ok()) return s;
  std::printf("wrote %s\n", (out / "result.json").string().c_str());
  if (!cloud) return absl::OkStatus();
  absl::StatusOr<PointCloud> colored = ColorByRelevancy(*cloud, 0);
  if (!colored.ok()) return colored.status();
  if (absl::Status s = WritePly(*colored, out / "cloud.ply"); !s.ok()) return s;
  std::printf("wrote %s (%zu points, coloured by prompt 0's relevancy)\n",
              (out / "cloud.ply").string().c_str(), colored->size());
  return absl::OkStatus();
}

struct Common {
  std::vector<std::string> prompts;
  v1::GroundingOptions options;
  fs::path out;
  ProgressStyle progress;
  int top = 5;
  double connect_timeout_s = 10;
  double call_timeout_s = 600;
  std::optional<v1::TaskSpec> task;  // --handover-human, --pick-place
};

absl::StatusOr<Common> ReadCommon(const ArgParser& parser) {
  Common c;
  c.prompts = parser.options("prompt");
  if (c.prompts.empty()) {
    return absl::InvalidArgumentError("--prompt is required: what to ground (repeat for more)");
  }
  if (c.prompts.size() > 8) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--prompt: %d given, at most 8", c.prompts.size()));
  }
  if (absl::Status s = ReadGroundingOptions(parser, &c.options); !s.ok()) return s;
  c.out = *parser.option("out");
  absl::StatusOr<ProgressStyle> progress = ParseProgressStyle(*parser.option("progress"));
  if (!progress.ok()) return progress.status();
  c.progress = *progress;
  absl::StatusOr<int> top = parser.IntOption("top");
  if (!top.ok()) return top.status();
  c.top = std::max(0, *top);
  absl::StatusOr<double> timeout = parser.DoubleOption("connect-timeout");
  if (!timeout.ok()) return timeout.status();
  c.connect_timeout_s = *timeout;
  absl::StatusOr<double> call_timeout = parser.DoubleOption("timeout");
  if (!call_timeout.ok()) return call_timeout.status();
  if (!(*call_timeout > 0)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--timeout: %g is not a positive number of seconds", *call_timeout));
  }
  c.call_timeout_s = *call_timeout;
  absl::StatusOr<std::optional<v1::TaskSpec>> task = client::TaskFromOptions(parser);
  if (!task.ok()) return task.status();
  c.task = *task;
  return c;
}

int GroundDatasetCommand(const ArgParser& parser, const std::string& server) {
  absl::StatusOr<Common> common = ReadCommon(parser);
  if (!common.ok()) return FailWith(common.status());
  const std::optional<std::string> dir = parser.option("dataset");
  if (!dir) return FailWith(absl::InvalidArgumentError("--dataset DIR is required with --server"));
  absl::StatusOr<Dataset> dataset = OpenDatasetFromArgs(parser, *dir);
  if (!dataset.ok()) return FailWith(dataset.status());
  absl::StatusOr<std::optional<v1::Scenario>> scenario = ReadScenarioFile(*dir);
  if (!scenario.ok()) return FailWith(scenario.status());

  v1::SessionConfig config;
  for (const std::string& p : common->prompts) config.add_prompts(p);
  absl::StatusOr<v1::GroundingMode> mode =
      client::ParseMode(parser.option("mode").value_or(dataset->has_depth() ? "rgbd" : "rgb"));
  if (!mode.ok()) return FailWith(mode.status());
  config.set_mode(*mode);
  if (std::optional<std::string> text = parser.option("workspace")) {
    absl::StatusOr<v1::Workspace> workspace = client::ParseWorkspace(*text);
    if (!workspace.ok()) return FailWith(workspace.status());
    *config.mutable_workspace() = *workspace;
  } else if (*scenario && (*scenario)->scene().has_workspace()) {
    *config.mutable_workspace() = (*scenario)->scene().workspace();
  } else {
    return FailWith(absl::InvalidArgumentError(absl::StrFormat(
        "--workspace is required for %s (it has no scenario.json to read it from): the box to "
        "reconstruct in the world frame, xmin,ymin,zmin,xmax,ymax,zmax metres",
        *dir)));
  }
  if (std::optional<std::string> scene = parser.option("simulated-scene")) {
    config.set_simulated_scene(*scene);
  } else if (*scenario) {
    config.set_simulated_scene((*scenario)->scene().name());
  }
  *config.mutable_options() = common->options;
  if (common->task) *config.mutable_task() = *common->task;
  if (std::optional<std::string> id = parser.option("session-id")) config.set_session_id(*id);

  client::CaptureOptions capture;
  absl::StatusOr<double> interval = parser.DoubleOption("interval");
  absl::StatusOr<int> stride = parser.IntOption("stride");
  absl::StatusOr<int> cell_width = parser.IntOption("cell-width");
  absl::StatusOr<int> columns = parser.IntOption("sheet-columns");
  for (const absl::Status& s :
       {interval.status(), stride.status(), cell_width.status(), columns.status()}) {
    if (!s.ok()) return FailWith(s);
  }
  if (*stride < 1) return FailWith(absl::InvalidArgumentError("--stride must be >= 1"));
  size_t max_frames = dataset->size();
  if (parser.option("max-frames")) {
    absl::StatusOr<int> n = parser.IntOption("max-frames");
    if (!n.ok()) return FailWith(n.status());
    if (*n < 1) return FailWith(absl::InvalidArgumentError("--max-frames must be >= 1"));
    max_frames = static_cast<size_t>(*n);
  }
  for (size_t i = 0; i < dataset->size() && capture.frame_indices.size() < max_frames;
       i += *stride) {
    capture.frame_indices.push_back(i);
  }
  capture.frame_interval_s = *interval;
  capture.connect_timeout_s = common->connect_timeout_s;
  capture.call_timeout_s = common->call_timeout_s;
  capture.jpeg = parser.flag("jpeg");
  if (absl::Status s = CreateOutDir(common->out); !s.ok()) return FailWith(s);

  if (!config.simulated_scene().empty()) {
    std::fprintf(stderr, "simulated scene '%s' (the oracle MLLM answers from its ground truth)\n",
                 config.simulated_scene().c_str());
  }
  GroundProgress progress(common->progress, stderr, static_cast<int>(capture.frame_indices.size()),
                          config.prompts_size(), *mode != v1::GROUNDING_MODE_SINGLE_VIEW);
  capture.on_frame_sent = [&](int index) { progress.FrameSent(index); };
  absl::StatusOr<net::ClientAccess> access = client::AccessFromOptions(parser);
  if (!access.ok()) return FailWith(access.status());
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = client::ConnectToServer(server, *access);
  if (!channel.ok()) return FailWith(channel.status());
  absl::StatusOr<client::GroundedCapture> grounded = client::GroundDataset(
      *channel, config, *dataset, [&](const v1::GroundEvent& e) { progress.Event(e); }, capture);
  progress.Finish();
  if (!grounded.ok()) {
    return FailWith(
        absl::Status(grounded.status().code(),
                     absl::StrFormat("server %s: %s", server, grounded.status().message())));
  }
  std::printf("%s", FormatResult(grounded->result, common->top).c_str());
  std::printf("%s", client::DescribeTask(grounded->result).c_str());
  if (!grounded->server_address.empty()) {
    // Behind a list of servers, the calls that name this session must go to this one.
    std::printf("session %s is kept on server %s\n", grounded->result.session_id().c_str(),
                grounded->server_address.c_str());
  }
  if (!grounded->frame_errors.empty()) {
    std::printf("%zu warning(s) from the server: frames refused or MLLM calls failed (above)\n",
                grounded->frame_errors.size());
  }
  if (absl::Status s = WriteResultAndCloud(common->out, grounded->result, grounded->cloud);
      !s.ok()) {
    return FailWith(s);
  }
  std::vector<PosedFrame> views;
  for (size_t index : capture.frame_indices) {
    absl::StatusOr<PosedFrame> frame = dataset->Load(index);
    if (!frame.ok()) return FailWith(frame.status());
    absl::StatusOr<PosedFrame> thumb = Thumbnail(*std::move(frame), *cell_width);
    if (!thumb.ok()) return FailWith(thumb.status());
    views.push_back(*std::move(thumb));
  }
  absl::StatusOr<cv::Mat> sheet =
      MakeGroundingSheet(views, grounded->result, grounded->points, *cell_width, *columns);
  if (!sheet.ok()) return FailWith(sheet.status());
  const fs::path sheet_path = common->out / "contact_sheet.png";
  if (!cv::imwrite(sheet_path.string(), *sheet)) {
    return FailWith(absl::InternalError("cannot write " + sheet_path.string()));
  }
  std::printf("wrote %s (%dx%d)\n", sheet_path.string().c_str(), sheet->cols, sheet->rows);
  return 0;
}

int RunAgentCommand(const ArgParser& parser, const std::string& agent) {
  absl::StatusOr<Common> common = ReadCommon(parser);
  if (!common.ok()) return FailWith(common.status());
  for (const char* name : {"dataset", "workspace", "simulated-scene"}) {
    if (parser.option(name)) {
      return FailWith(absl::InvalidArgumentError(absl::StrFormat(
          "--%s is for --server; an agent scans its own scene with its own workspace", name)));
    }
  }
  v1::TaskRequest request;
  for (const std::string& p : common->prompts) request.add_prompts(p);
  if (std::optional<std::string> text = parser.option("mode")) {
    absl::StatusOr<v1::GroundingMode> mode = client::ParseMode(*text);
    if (!mode.ok()) return FailWith(mode.status());
    request.set_mode(*mode);
  }
  int views = 10;
  if (parser.option("views")) {
    absl::StatusOr<int> v = parser.IntOption("views");
    if (!v.ok()) return FailWith(v.status());
    views = *v;
    request.set_views(*v);
  }
  request.set_ground_only(parser.flag("ground-only"));
  *request.mutable_options() = common->options;
  if (common->task) *request.mutable_task() = *common->task;
  if (absl::Status s = CreateOutDir(common->out); !s.ok()) return FailWith(s);

  GroundProgress progress(common->progress, stderr, views, request.prompts_size(),
                          request.mode() != v1::GROUNDING_MODE_SINGLE_VIEW);
  std::string ply;
  absl::StatusOr<net::ClientAccess> access = client::AccessFromOptions(parser);
  if (!access.ok()) return FailWith(access.status());
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = client::ConnectToServer(agent, *access);
  if (!channel.ok()) return FailWith(channel.status());
  absl::StatusOr<v1::TaskOutcome> outcome = client::RunAgentTask(
      *channel, request,
      [&](const v1::TaskEvent& e) {
        if (e.has_progress()) progress.AgentLine(e.progress());
        if (!e.has_grounding()) return;
        // The agent sends a frame as it captures it, so an accepted frame has been sent.
        if (e.grounding().has_frame_accepted()) {
          progress.FrameSent(e.grounding().frame_accepted().frame_index());
        }
        if (e.grounding().has_cloud_ready()) ply = e.grounding().cloud_ready().ply();
        progress.Event(e.grounding());
      },
      common->connect_timeout_s);
  progress.Finish();
  if (!outcome.ok()) {
    return FailWith(
        absl::Status(outcome.status().code(),
                     absl::StrFormat("agent %s: %s", agent, outcome.status().message())));
  }
  std::printf("agent: %d frames sent (%d views out of reach), scan %.2f s, task %.2f s\n",
              outcome->frames_sent(), outcome->views_skipped(), outcome->scan_s(),
              outcome->total_s());
  std::printf("%s", FormatResult(outcome->result(), common->top).c_str());
  std::printf("%s", client::DescribeTask(outcome->result()).c_str());
  if (outcome->steps().empty()) {
    std::printf("nothing executed%s\n", request.ground_only() ? " (--ground-only)" : "");
  }
  for (const v1::ExecutedStep& s : outcome->steps()) {
    std::printf("executed %-9s %.2f s\n", s.name().c_str(), s.duration_s());
  }
  if (outcome->holding() != v1::TaskOutcome::HOLDING_UNKNOWN) {
    std::printf("holding the object after the lift: %s\n",
                outcome->holding() == v1::TaskOutcome::HOLDING_YES ? "yes" : "no");
  }
  std::optional<PointCloud> cloud;
  if (!ply.empty()) {
    absl::StatusOr<PointCloud> decoded = DecodePly(ply, "PointCloudReady.ply");
    if (!decoded.ok()) return FailWith(decoded.status());
    cloud = *std::move(decoded);
  }
  if (absl::Status s = WriteResultAndCloud(common->out, outcome->result(), cloud); !s.ok()) {
    return FailWith(s);
  }
  return 0;
}

}  // namespace

int RunGroundCommand(const std::vector<std::string>& args) {
  ArgParser parser(
      "p2a ground (--server HOST:PORT --dataset DIR | --agent HOST:PORT) --prompt TEXT "
      "[--prompt TEXT ...] [options]",
      kSummary);
  AddOptions(&parser);
  if (int code; !parser.ParseOrExit(args, &code)) return code;
  const std::optional<std::string> server = parser.option("server"), agent = parser.option("agent");
  if (server.has_value() == agent.has_value()) {
    std::fprintf(stderr,
                 "error: give one of --server HOST:PORT (with --dataset) or --agent "
                 "HOST:PORT\n");
    return 2;
  }
  return server ? GroundDatasetCommand(parser, *server) : RunAgentCommand(parser, *agent);
}

}  // namespace p2a::cli
