// Fusion speed: 10 RGB-D frames at 640x360 with one relevancy mask each, into the workspace box
// at 2 mm, on the CPU here, against Open3D's ScalableTSDFVolume on the same frames in the same
// run; the frames can be packed for the CUDA measurement on the GPU machine (p2a-fusion-bench).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "bench/bench_util.h"
#include "bench/benchmarks.h"
#include "bench/sim_scan.h"
#include "bench/world_options.h"
#include "common/io/image_codec.h"
#include "common/pointing/relevancy_mask.h"
#include "server/field/tsdf/frame_pack.h"
#include "server/field/tsdf/rgbd_field.h"
#include "sim/oracle.h"
#include "sim/scenario.h"

namespace p2a::bench {
namespace {

namespace fs = std::filesystem;

absl::StatusOr<tsdf::FramePack> RenderPack(const sim::Scenario& scenario, int views,
                                           const RgbdFieldOptions& field_options,
                                           const BenchWorld& world) {
  absl::StatusOr<sim::SimulatedScan> scan = RenderScan(scenario, views, world.noise, 0);
  if (!scan.ok()) return scan.status();
  absl::StatusOr<tsdf::VolumeSpec> spec =
      RgbdVolumeSpec(scenario.scene.workspace_W(), 1, field_options);
  if (!spec.ok()) return spec.status();
  tsdf::FramePack pack;
  pack.spec = *spec;
  absl::StatusOr<sim::OracleOptions> oracle_options = world.Oracle("default");
  if (!oracle_options.ok()) return oracle_options.status();
  const sim::Oracle oracle(scenario.scene, *oracle_options);
  for (size_t i = 0; i < scan->frames.size(); ++i) {
    const PosedFrame& view = scan->frames[i];
    // The oracle sees the image, which was taken at the true pose.
    absl::StatusOr<sim::OracleAnswer> answer =
        oracle.Answer(scenario.prompts.front(), view.camera, scan->true_poses[i]);
    if (!answer.ok()) return answer.status();
    tsdf::PackedFrame frame;
    frame.camera = view.camera.intrinsics();
    frame.X_CW = view.pose.X_CW().ToKernel();
    frame.depth_m.assign(view.depth.ptr<float>(), view.depth.ptr<float>() + view.depth.total());
    frame.color_bgr.assign(view.color.ptr<uint8_t>(),
                           view.color.ptr<uint8_t>() + 3 * view.color.total());
    frame.mask =
        QuantizeMask(RelevancyMask(answer->points, view.camera.width(), view.camera.height(),
                                   MaskSigmaPx(view.camera.width())));
    pack.frames.push_back(std::move(frame));
  }
  return pack;
}

// Median milliseconds to fuse the whole pack into a fresh CPU volume.
double CpuFusionMs(const tsdf::FramePack& pack, int repeats) {
  std::vector<double> times;
  for (int r = 0; r <= repeats; ++r) {
    std::unique_ptr<tsdf::TsdfFusion> fusion = tsdf::MakeCpuTsdfFusion(pack.spec);
    const auto start = std::chrono::steady_clock::now();
    for (const tsdf::PackedFrame& f : pack.frames) {
      const tsdf::FusionFrame frame{f.depth_m.data(), f.color_bgr.data(), f.camera, f.X_CW};
      fusion->IntegrateRelevancy(fusion->IntegrateGeometry(frame), f.mask.data(), 0);
    }
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (r > 0) times.push_back(ms);  // the first run pays for page faults of the new volume
  }
  std::sort(times.begin(), times.end());
  return times[times.size() / 2];
}

// Writes the frames as PNGs with Open3D's conventions (world-to-camera extrinsics, mm depth).
absl::Status WriteOpen3dFrames(const tsdf::FramePack& pack, const fs::path& dir) {
  fs::create_directories(dir);
  nlohmann::json meta;
  for (size_t i = 0; i < pack.frames.size(); ++i) {
    const tsdf::PackedFrame& f = pack.frames[i];
    const cv::Mat color(f.camera.height, f.camera.width, CV_8UC3,
                        const_cast<uint8_t*>(f.color_bgr.data()));
    const cv::Mat depth(f.camera.height, f.camera.width, CV_32FC1,
                        const_cast<float*>(f.depth_m.data()));
    absl::StatusOr<std::string> color_png = EncodeColor(color, ImageFormat::kPng);
    absl::StatusOr<std::string> depth_png = EncodeDepthPng(depth, 1e-3);
    if (!color_png.ok()) return color_png.status();
    if (!depth_png.ok()) return depth_png.status();
    const std::string color_name = absl::StrFormat("color_%02d.png", i);
    const std::string depth_name = absl::StrFormat("depth_%02d.png", i);
    if (absl::Status s = WriteFileBytes(dir / color_name, *color_png); !s.ok()) return s;
    if (absl::Status s = WriteFileBytes(dir / depth_name, *depth_png); !s.ok()) return s;
    nlohmann::json extrinsic = nlohmann::json::array();
    for (int r = 0; r < 4; ++r) {
      extrinsic.push_back(r < 3 ? nlohmann::json{f.X_CW.r[3 * r], f.X_CW.r[3 * r + 1],
                                                 f.X_CW.r[3 * r + 2], f.X_CW.t[r]}
                                : nlohmann::json{0, 0, 0, 1});
    }
    meta["frames"].push_back({{"color", color_name},
                              {"depth", depth_name},
                              {"intrinsics",
                               {{"w", f.camera.width},
                                {"h", f.camera.height},
                                {"fx", f.camera.fx},
                                {"fy", f.camera.fy},
                                {"cx", f.camera.cx},
                                {"cy", f.camera.cy}}},
                              {"extrinsic", extrinsic}});
  }
  return WriteFileBytes(dir / "frames.json", meta.dump(1));
}

absl::StatusOr<nlohmann::json> RunOpen3d(const tsdf::FramePack& pack, int repeats) {
  const fs::path dir = fs::temp_directory_path() / absl::StrFormat("p2a_open3d_%d", getpid());
  if (absl::Status s = WriteOpen3dFrames(pack, dir); !s.ok()) return s;
  const char* source = std::getenv("P2A_SOURCE_DIR");
  const fs::path script = fs::path(source ? source : P2A_SOURCE_DIR) / "bench/open3d_fusion.py";
  const std::string command = absl::StrFormat(
      "/usr/bin/python3 %s %s %g %g %g %d", script.string(), dir.string(), pack.spec.voxel_size_m,
      pack.spec.truncation_m, pack.spec.max_depth_m, repeats);
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return absl::InternalError("cannot start " + command);
  std::string output;
  char buffer[512];
  while (fgets(buffer, sizeof(buffer), pipe)) output += buffer;
  const int status = pclose(pipe);
  fs::remove_all(dir);
  nlohmann::json result = nlohmann::json::parse(output, nullptr, false);
  if (status != 0 || result.is_discarded()) {
    return absl::UnavailableError(
        absl::StrFormat("Open3D run failed (is Debian's python3-open3d installed?): %s", command));
  }
  return result;
}

}  // namespace

int RunFusionBench(const std::vector<std::string>& args) {
  ArgParser parser(
      "p2a-bench fusion [options]",
      "TSDF + relevancy fusion of 10 simulated RGB-D frames at 640x360 into the workspace at\n"
      "2 mm: this project's CPU backend against Open3D's ScalableTSDFVolume (geometry and\n"
      "colour only, so Open3D does less work) on the same frames, in one run.");
  parser.AddOption("scenario", "built-in scenario name or scenario JSON file to render",
                   "office_supplies");
  AddWorldOptions(&parser);
  parser.AddOption("views", "frames", "10");
  parser.AddOption("voxel", "voxel size in metres", "0.002");
  parser.AddOption("repeats", "timed repeats (median reported)", "5");
  parser.AddFlag("no-open3d", "skip the Open3D comparison");
  parser.AddOption("pack", "also write the frames as a pack for p2a-fusion-bench", std::nullopt);
  parser.AddOption("cuda-json", "merge cuda_ms from p2a-fusion-bench --json output", std::nullopt);
  parser.AddOption("json", "write the results to this JSON file", std::nullopt);
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<int> views = parser.IntOption("views");
  absl::StatusOr<int> repeats = parser.IntOption("repeats");
  absl::StatusOr<double> voxel = parser.DoubleOption("voxel");
  for (const absl::Status& st : {views.status(), repeats.status(), voxel.status()}) {
    if (!st.ok()) return FailWith(st);
  }
  if (*views < 1 || *repeats < 1) {
    return FailWith(absl::InvalidArgumentError("--views and --repeats must be >= 1"));
  }
  absl::StatusOr<BenchWorld> world = WorldFromArgs(parser, 0);
  if (!world.ok()) return FailWith(world.status());
  absl::StatusOr<sim::Scenario> scenario = world->Scene(*parser.option("scenario"));
  if (!scenario.ok()) return FailWith(scenario.status());
  std::printf("%s", world->Describe("default").c_str());
  RgbdFieldOptions field_options;
  field_options.voxel_size_m = *voxel;
  absl::StatusOr<tsdf::FramePack> pack = RenderPack(*scenario, *views, field_options, *world);
  if (!pack.ok()) return FailWith(pack.status());
  if (std::optional<std::string> path = parser.option("pack")) {
    if (std::string error = tsdf::WriteFramePack(*pack, *path); !error.empty()) {
      return FailWith(absl::InternalError(error));
    }
  }
  const tsdf::VolumeSpec& s = pack->spec;
  const double cpu_ms = CpuFusionMs(*pack, *repeats);
  nlohmann::json doc = {{"benchmark", "fusion"},
                        {"scenario", scenario->name()},
                        {"frames", pack->frames.size()},
                        {"width", pack->frames[0].camera.width},
                        {"height", pack->frames[0].camera.height},
                        {"voxel_m", s.voxel_size_m},
                        {"volume_voxels", {s.voxels(0), s.voxels(1), s.voxels(2)}},
                        {"cpu_ms", cpu_ms},
                        {"cpu_ms_per_frame", cpu_ms / pack->frames.size()},
                        {"machine", MachineDescription()}};
  std::printf("%zu frames %dx%d into %dx%dx%d voxels of %.1f mm\n", pack->frames.size(),
              pack->frames[0].camera.width, pack->frames[0].camera.height, s.voxels(0), s.voxels(1),
              s.voxels(2), s.voxel_size_m * 1e3);
  std::printf("cpu     %8.1f ms (%.1f ms per frame, geometry + colour + relevancy)\n", cpu_ms,
              cpu_ms / pack->frames.size());
  if (!parser.flag("no-open3d")) {
    absl::StatusOr<nlohmann::json> open3d = RunOpen3d(*pack, *repeats);
    if (!open3d.ok()) return FailWith(open3d.status());
    const double open3d_ms = (*open3d)["open3d_ms"].get<double>();
    doc["open3d_ms"] = open3d_ms;
    doc["open3d_version"] = (*open3d)["open3d_version"];
    doc["speedup_vs_open3d"] = open3d_ms / cpu_ms;
    std::printf("open3d  %8.1f ms (%.1f ms per frame, geometry + colour)  -> %.1fx\n", open3d_ms,
                open3d_ms / pack->frames.size(), open3d_ms / cpu_ms);
  }
  if (std::optional<std::string> path = parser.option("cuda-json")) {
    absl::StatusOr<std::string> text = ReadFileBytes(*path);
    if (!text.ok()) return FailWith(text.status());
    nlohmann::json cuda = nlohmann::json::parse(*text, nullptr, false);
    if (cuda.is_discarded() || !cuda.contains("cuda_ms")) {
      return FailWith(absl::InvalidArgumentError(*path + " holds no cuda_ms"));
    }
    doc["cuda_ms"] = cuda["cuda_ms"];
    std::printf("cuda    %8.3f ms (from %s)\n", cuda["cuda_ms"].get<double>(), path->c_str());
  }
  doc["peak_rss_mib"] = PeakRssMib();
  std::printf("peak memory %.0f MiB\n", PeakRssMib());
  if (std::optional<std::string> json = parser.option("json")) {
    if (absl::Status st = WriteText(*json, doc.dump(2) + "\n"); !st.ok()) return FailWith(st);
  }
  return 0;
}

}  // namespace p2a::bench
