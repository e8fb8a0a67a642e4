// Times the simulator's renderer: a scenario's scan views rendered with colour, depth and labels.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "bench/bench_util.h"
#include "bench/benchmarks.h"
#include "bench/world_options.h"
#include "common/geometry/scan_planner.h"
#include "sim/renderer.h"
#include "sim/scenario.h"

namespace p2a::bench {

int RunRenderBench(const std::vector<std::string>& args) {
  ArgParser parser("p2a-bench render [options]",
                   "Renders a scenario's scan views (colour, depth and labels, D435i-like camera)\n"
                   "several times and reports the fastest and the median time per set of views.");
  parser.AddOption("scenario", "built-in scenario name or scenario JSON file", "desk_markers");
  AddSplitOption(&parser);
  parser.AddOption("views", "views per set", "10");
  parser.AddOption("width", "image width", "640");
  parser.AddOption("height", "image height", "360");
  parser.AddOption("repeat", "sets to render", "5");
  parser.AddOption("threads", "render threads, 0 for all cores", "0");
  parser.AddFlag("noise", "with depth noise");
  parser.AddOption("json", "also write the results to this JSON file", std::nullopt);
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<sim::Split> split = SplitFromArgs(parser);
  if (!split.ok()) return FailWith(split.status());
  absl::StatusOr<sim::Scenario> scenario = SceneInSplit(*parser.option("scenario"), *split);
  if (!scenario.ok()) return FailWith(scenario.status());
  std::printf("scenario %s (split %s)\n", scenario->name().c_str(), SplitOf({*scenario}).c_str());
  int values[5];
  const char* names[5] = {"views", "width", "height", "repeat", "threads"};
  for (int i = 0; i < 5; ++i) {
    absl::StatusOr<int> v = parser.IntOption(names[i]);
    if (!v.ok()) return FailWith(v.status());
    if (*v < (i == 4 ? 0 : 1)) {
      return FailWith(absl::InvalidArgumentError(
          absl::StrFormat("--%s must be >= %d, got %d", names[i], i == 4 ? 0 : 1, *v)));
    }
    values[i] = *v;
  }
  const auto [views, width, height, repeat, threads] =
      std::tuple{values[0], values[1], values[2], values[3], values[4]};
  absl::StatusOr<PinholeCamera> camera = D435iColorCamera(width, height);
  if (!camera.ok()) return FailWith(camera.status());
  ScanOptions scan = ScanOptionsForWorkspace(scenario->scene.workspace_W().min(),
                                             scenario->scene.workspace_W().max());
  scan.num_views = views;
  absl::StatusOr<std::vector<CameraPose>> poses = PlanScan(scan);
  if (!poses.ok()) return FailWith(poses.status());
  sim::RenderOptions options;
  options.threads = threads;
  options.depth_noise.enabled = parser.flag("noise");

  std::vector<double> seconds;
  for (int r = 0; r < repeat; ++r) {
    const auto start = std::chrono::steady_clock::now();
    for (const CameraPose& pose : *poses) {
      absl::StatusOr<sim::RenderedView> view = sim::Render(scenario->scene, *camera, pose, options);
      if (!view.ok()) return FailWith(view.status());
    }
    seconds.push_back(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(seconds.begin(), seconds.end());
  const double best = seconds.front(), median = seconds[seconds.size() / 2];
  std::printf("render %s: %d views at %dx%d (colour, depth, labels%s), %d sets, threads=%d\n",
              scenario->name().c_str(), views, width, height,
              options.depth_noise.enabled ? ", depth noise" : "", repeat, threads);
  std::printf("  best %.3f s, median %.3f s per set (%.1f ms per view), peak RSS %.0f MiB\n", best,
              median, 1e3 * median / views, PeakRssMib());
  std::printf("  machine: %s\n", MachineDescription().c_str());
  if (const std::optional<std::string> path = parser.option("json")) {
    const nlohmann::json doc = {{"benchmark", "render"},
                                {"scenario", scenario->name()},
                                {"views", views},
                                {"width", width},
                                {"height", height},
                                {"threads", threads},
                                {"best_s", best},
                                {"median_s", median},
                                {"peak_rss_mib", PeakRssMib()},
                                {"machine", MachineDescription()}};
    if (absl::Status s = WriteText(*path, doc.dump(1) + "\n"); !s.ok()) return FailWith(s);
  }
  return 0;
}

}  // namespace p2a::bench
