#include "client/cli/dataset_commands.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "absl/strings/str_format.h"
#include "common/geometry/depth_reprojection.h"
#include "common/io/dataset.h"
#include "common/io/nerfstudio.h"
#include "common/io/ply.h"
#include "common/util/arg_parser.h"
#include "common/util/compute_device.h"

namespace p2a::cli {
namespace {

constexpr char kDatasetUsage[] =
    "p2a dataset info|check|export ...\n\n"
    "  info DIR      frames, format, intrinsics and the extent of the camera path\n"
    "  check DIR     depth of consecutive frames reprojected with the poses: proves the pose\n"
    "                convention (camera-to-world) against its inverse\n"
    "  export DIR OUT  write DIR as a nerfstudio transforms.json folder, and optionally a\n"
    "                fused point cloud PLY\n\n"
    "Run `p2a dataset VERB --help` for the options of each.";

absl::StatusOr<Dataset> OpenFromArgs(const ArgParser& parser) {
  return OpenDatasetFromArgs(parser, parser.positional("DIR"));
}

int Info(const std::vector<std::string>& args) {
  ArgParser parser("p2a dataset info DIR [options]", "Print what a capture folder holds.");
  parser.AddPositional("DIR", "the capture folder");
  AddDatasetOpenOptions(&parser);
  if (int code; !parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<Dataset> dataset = OpenFromArgs(parser);
  if (!dataset.ok()) return FailWith(dataset.status());
  const FrameRecord& first = dataset->frames().front();
  Eigen::Vector3d lo = first.pose.position_W(), hi = lo;
  for (const FrameRecord& f : dataset->frames()) {
    lo = lo.cwiseMin(f.pose.position_W());
    hi = hi.cwiseMax(f.pose.position_W());
  }
  std::printf("format      %s\nframes      %zu (%s ... %s)\ndepth       %s\n",
              std::string(DatasetFormatName(dataset->format())).c_str(), dataset->size(),
              first.id.c_str(), dataset->frames().back().id.c_str(),
              dataset->has_depth() ? "yes" : "no (RGB only)");
  std::printf("camera      %dx%d fx=%.2f fy=%.2f cx=%.2f cy=%.2f (hfov %.1f deg)\n",
              first.camera.width(), first.camera.height(), first.camera.fx(), first.camera.fy(),
              first.camera.cx(), first.camera.cy(), first.camera.HorizontalFov() * 180 / M_PI);
  std::printf("camera path x [%.3f, %.3f] y [%.3f, %.3f] z [%.3f, %.3f] m\n", lo.x(), hi.x(),
              lo.y(), hi.y(), lo.z(), hi.z());
  return 0;
}

int Check(const std::vector<std::string>& args) {
  ArgParser parser("p2a dataset check DIR [options]",
                   "Reproject the depth of each frame into the next with the loaded poses and\n"
                   "with the inverse convention; a correct loader gives millimetres, the inverse\n"
                   "centimetres or more.");
  parser.AddPositional("DIR", "the capture folder (needs depth)");
  AddDatasetOpenOptions(&parser);
  parser.AddOption("pairs", "how many consecutive frame pairs to check", "5");
  if (int code; !parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<int> pairs = parser.IntOption("pairs");
  if (!pairs.ok()) return FailWith(pairs.status());
  absl::StatusOr<Dataset> dataset = OpenFromArgs(parser);
  if (!dataset.ok()) return FailWith(dataset.status());
  if (!dataset->has_depth()) {
    return FailWith(absl::FailedPreconditionError("check needs depth; this data set is RGB only"));
  }
  int worse = 0, checked = 0;
  for (size_t i = 0; i + 1 < dataset->size() && checked < *pairs; ++i, ++checked) {
    absl::StatusOr<PosedFrame> a = dataset->Load(i), b = dataset->Load(i + 1);
    if (!a.ok()) return FailWith(a.status());
    if (!b.ok()) return FailWith(b.status());
    absl::StatusOr<ReprojectionStats> right = ReprojectDepth(*a, *b);
    PosedFrame a_inv = *a, b_inv = *b;
    a_inv.pose = CameraPose::FromCameraFromWorld(a->pose.X_WC());
    b_inv.pose = CameraPose::FromCameraFromWorld(b->pose.X_WC());
    absl::StatusOr<ReprojectionStats> inverse = ReprojectDepth(a_inv, b_inv);
    if (!right.ok()) return FailWith(right.status());
    const double inverse_mm = inverse.ok() ? inverse->median_abs_dz_m * 1e3 : INFINITY;
    const bool ok = right->median_abs_dz_m * 1e3 * 2 < inverse_mm;
    worse += ok ? 0 : 1;
    std::printf(
        "%s -> %s  median |dz| %6.2f mm (%4.1f%% under 2 cm, %zu px)  inverse %8.1f mm  %s\n",
        a->id.c_str(), b->id.c_str(), right->median_abs_dz_m * 1e3, 100 * right->fraction_within,
        right->compared, inverse_mm, ok ? "ok" : "SUSPICIOUS");
  }
  std::printf("%s\n", worse == 0 ? "poses are consistent with the depth (camera-to-world)"
                                 : "some pairs agree no better than the inverse convention");
  return worse == 0 ? 0 : 1;
}

int Export(const std::vector<std::string>& args) {
  ArgParser parser("p2a dataset export DIR OUT [options]",
                   "Write the capture as a nerfstudio folder (transforms.json, images/, depth/)\n"
                   "that nerfstudio, instant-ngp and this project open.");
  parser.AddPositional("DIR", "the capture folder");
  parser.AddPositional("OUT", "the folder to write (created)");
  AddDatasetOpenOptions(&parser);
  parser.AddFlag("jpeg", "write colour as JPEG instead of PNG");
  parser.AddOption("cloud", "also write the depth of all frames as one world-frame PLY", "");
  parser.AddOption("stride", "point cloud: keep every stride-th pixel", "4");
  parser.AddOption("max-depth", "point cloud: ignore depth beyond this many metres", "3.0");
  parser.AddOption("device", "point cloud backend: cpu or cuda", "cpu");
  if (int code; !parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<int> stride = parser.IntOption("stride");
  if (!stride.ok()) return FailWith(stride.status());
  if (*stride < 1) return FailWith(absl::InvalidArgumentError("--stride must be >= 1"));
  absl::StatusOr<double> max_depth = parser.DoubleOption("max-depth");
  if (!max_depth.ok()) return FailWith(max_depth.status());
  absl::StatusOr<ComputeDevice> device = ParseComputeDevice(*parser.option("device"));
  if (!device.ok()) return FailWith(device.status());
  absl::StatusOr<Dataset> dataset = OpenFromArgs(parser);
  if (!dataset.ok()) return FailWith(dataset.status());

  const std::string cloud_path = *parser.option("cloud");
  absl::StatusOr<std::unique_ptr<kernels::DepthUnprojector>> unprojector =
      MakeDepthUnprojector(*device);
  if (!unprojector.ok()) return FailWith(unprojector.status());
  PointCloud cloud;
  std::vector<PosedFrame> frames;
  double unproject_ms = 0;
  for (size_t i = 0; i < dataset->size(); ++i) {
    absl::StatusOr<PosedFrame> frame = dataset->Load(i);
    if (!frame.ok()) return FailWith(frame.status());
    if (isatty(STDERR_FILENO))
      std::fprintf(stderr, "\rloaded %zu/%zu frames", i + 1, dataset->size());
    if (!cloud_path.empty() && !frame->depth.empty()) {
      cv::Mat units;
      frame->depth.convertTo(units, CV_16U, 1000.0);
      kernels::UnprojectOptions options;
      options.stride = *stride;
      options.max_depth_m = static_cast<float>(*max_depth);
      std::vector<kernels::Vec3f> points;
      const auto start = std::chrono::steady_clock::now();
      if (!(*unprojector)
               ->Unproject({units.ptr<uint16_t>(), units.cols, units.rows, 1e-3f},
                           frame->camera.intrinsics(), frame->pose.X_WC().ToKernel(), options,
                           &points)) {
        return FailWith(
            absl::InternalError("depth unprojection failed: " + (*unprojector)->last_error()));
      }
      unproject_ms +=
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count();
      const int out_w = kernels::SampledCount(units.cols, *stride);
      for (size_t p = 0; p < points.size(); ++p) {
        if (std::isnan(points[p].x)) continue;
        const int u = static_cast<int>(p % out_w) * *stride,
                  v = static_cast<int>(p / out_w) * *stride;
        const cv::Vec3b bgr = frame->color.at<cv::Vec3b>(v, u);
        cloud.points.emplace_back(points[p].x, points[p].y, points[p].z);
        cloud.colors_rgb.push_back({bgr[2], bgr[1], bgr[0]});
      }
    }
    frames.push_back(std::move(*frame));
  }
  if (isatty(STDERR_FILENO)) std::fprintf(stderr, "\n");
  NerfstudioWriteOptions options;
  options.color_format = parser.flag("jpeg") ? ImageFormat::kJpeg : ImageFormat::kPng;
  if (absl::Status s = WriteNerfstudioDataset(frames, parser.positional("OUT"), options); !s.ok()) {
    return FailWith(s);
  }
  std::printf("wrote %zu frames to %s/transforms.json\n", frames.size(),
              parser.positional("OUT").c_str());
  if (!cloud_path.empty()) {
    if (absl::Status s = WritePly(cloud, cloud_path); !s.ok()) return FailWith(s);
    std::printf("wrote %zu points to %s (unprojection on %s: %.1f ms for %zu frames)\n",
                cloud.size(), cloud_path.c_str(), std::string(ComputeDeviceName(*device)).c_str(),
                unproject_ms, frames.size());
  }
  return 0;
}

}  // namespace

void AddDatasetOpenOptions(ArgParser* parser) {
  parser->AddOption("format", "auto, tsdf-fusion, redwood or nerfstudio", "auto");
  parser->AddOption("split", "Blender-style data: which transforms_<split>.json", "train");
  parser->AddFlag("skip-missing", "skip frames whose images are absent (data set subsets)");
}

absl::StatusOr<Dataset> OpenDatasetFromArgs(const ArgParser& parser, const std::string& dir) {
  absl::StatusOr<DatasetFormat> format = ParseDatasetFormat(*parser.option("format"));
  if (!format.ok()) return format.status();
  DatasetOpenOptions options;
  options.format = *format;
  options.split = *parser.option("split");
  options.skip_missing_frames = parser.flag("skip-missing");
  return Dataset::Open(dir, options);
}

int RunDatasetCommand(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::printf("usage: %s\n", kDatasetUsage);
    return args.empty() ? 2 : 0;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "info") return Info(rest);
  if (args[0] == "check") return Check(rest);
  if (args[0] == "export") return Export(rest);
  std::fprintf(stderr, "error: unknown dataset command '%s'\n\nusage: %s\n", args[0].c_str(),
               kDatasetUsage);
  return 2;
}

}  // namespace p2a::cli
