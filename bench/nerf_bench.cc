// RGB field (NeRF) training: the paper's 300 iterations at 4096 rays on a scenario's default scan,
// on the CPU here, scored on held-out views (colour PSNR, median depth error against the
// renderer's depth). The views can be packed for the CUDA measurement on the GPU machine
// (p2a-nerf-bench PACK), whose JSON this command can merge.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "bench/bench_util.h"
#include "bench/benchmarks.h"
#include "bench/sim_scan.h"
#include "bench/world_options.h"
#include "common/io/image_codec.h"
#include "server/field/nerf/nerf_eval.h"
#include "server/field/nerf/rgb_field.h"
#include "sim/renderer.h"
#include "sim/scenario.h"

namespace p2a::bench {
namespace {

// Training views: the default scan. Held-out views: the planner's evaluation views, scored where
// the true surface lies in the workspace (the table beyond it is outside the field's box).
absl::StatusOr<nerf::ViewPack> RenderViewPack(const sim::Scenario& scenario, int views, int width,
                                              int height) {
  absl::StatusOr<PinholeCamera> camera = D435iColorCamera(width, height);
  if (!camera.ok()) return camera.status();
  const ScanOptions scan = ScanOptionsFor(scenario, views);
  absl::StatusOr<std::vector<CameraPose>> train = PlanScan(scan);
  absl::StatusOr<std::vector<CameraPose>> held_out = PlanEvaluationViews(scan);
  if (!train.ok()) return train.status();
  if (!held_out.ok()) return held_out.status();
  const Eigen::AlignedBox3d ws = scenario.scene.workspace_W();
  nerf::ViewPack pack;
  pack.box = RgbField::FieldBox(ws, RgbFieldOptions{});
  pack.crop = RgbField::CloudCrop(ws);
  for (const CameraPose& pose : *train) {
    absl::StatusOr<sim::RenderedView> view = sim::Render(scenario.scene, *camera, pose);
    if (!view.ok()) return view.status();
    pack.train.push_back(PackColourView(view->color, *camera, pose));
  }
  for (const CameraPose& pose : *held_out) {
    absl::StatusOr<sim::RenderedView> view = sim::Render(scenario.scene, *camera, pose);
    if (!view.ok()) return view.status();
    nerf::PackedView v = PackColourView(view->color, *camera, pose);
    v.depth_z.assign(camera->width() * camera->height(), 0.f);
    for (int y = 0; y < camera->height(); ++y) {
      for (int x = 0; x < camera->width(); ++x) {
        const float z = view->depth.at<float>(y, x);
        if (z <= 0.f) continue;
        const Eigen::Vector3d p_W = pose.CameraToWorld(camera->Unproject(Eigen::Vector2d(x, y), z));
        if (ws.contains(p_W)) v.depth_z[y * camera->width() + x] = z;
      }
    }
    pack.held_out.push_back(std::move(v));
  }
  return pack;
}

nlohmann::json ToJson(const nerf::NerfEvaluation& e) {
  return nlohmann::json::parse(nerf::EvaluationJson(e));
}

}  // namespace

int RunNerfBench(const std::vector<std::string>& args) {
  ArgParser parser(
      "p2a-bench nerf [options]",
      "Trains the RGB field (default model, CPU) for 300 iterations of 4096 rays on a scenario's\n"
      "default scan and scores held-out views: training time, colour PSNR and median depth\n"
      "error. --pack writes the views for p2a-nerf-bench on a GPU machine; --cuda-json merges\n"
      "that run's JSON.");
  parser.AddOption("scenario", "built-in scenario name or scenario JSON file to render",
                   "office_supplies");
  AddSplitOption(&parser);
  parser.AddOption("views", "training views", "10");
  parser.AddOption("width", "image width", "640");
  parser.AddOption("height", "image height", "360");
  parser.AddOption("iterations", "training iterations", "300");
  parser.AddOption("rays", "rays per batch", "4096");
  parser.AddFlag("no-cpu", "skip the CPU run (only write the pack or merge)");
  parser.AddOption("pack", "also write the views as a pack for p2a-nerf-bench", std::nullopt);
  parser.AddOption("cuda-json", "merge the cuda results of p2a-nerf-bench --json", std::nullopt);
  parser.AddOption("json", "write the results to this JSON file", std::nullopt);
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<int> views = parser.IntOption("views");
  absl::StatusOr<int> width = parser.IntOption("width");
  absl::StatusOr<int> height = parser.IntOption("height");
  absl::StatusOr<int> iterations = parser.IntOption("iterations");
  absl::StatusOr<int> rays = parser.IntOption("rays");
  for (const absl::Status& st :
       {views.status(), width.status(), height.status(), iterations.status(), rays.status()}) {
    if (!st.ok()) return FailWith(st);
  }
  if (*views < 1 || *iterations < 1 || *rays < 1) {
    return FailWith(absl::InvalidArgumentError(absl::StrFormat(
        "--views %d, --iterations %d and --rays %d must be >= 1", *views, *iterations, *rays)));
  }
  absl::StatusOr<sim::Split> split = SplitFromArgs(parser);
  if (!split.ok()) return FailWith(split.status());
  absl::StatusOr<sim::Scenario> scenario = SceneInSplit(*parser.option("scenario"), *split);
  if (!scenario.ok()) return FailWith(scenario.status());
  std::printf("scenario %s (split %s)\n", scenario->name().c_str(), SplitOf({*scenario}).c_str());
  absl::StatusOr<nerf::ViewPack> pack = RenderViewPack(*scenario, *views, *width, *height);
  if (!pack.ok()) return FailWith(pack.status());
  if (std::optional<std::string> path = parser.option("pack")) {
    if (std::string error = nerf::WriteViewPack(*pack, *path); !error.empty()) {
      return FailWith(absl::InternalError(error));
    }
    std::printf("wrote %s (%zu training, %zu held-out views)\n", path->c_str(), pack->train.size(),
                pack->held_out.size());
  }
  nlohmann::json doc = {{"benchmark", "nerf"},
                        {"scenario", scenario->name()},
                        {"views", pack->train.size()},
                        {"held_out_views", pack->held_out.size()},
                        {"width", *width},
                        {"height", *height},
                        {"machine", MachineDescription()}};
  if (!parser.flag("no-cpu")) {
    std::unique_ptr<nerf::NerfTrainer> trainer =
        nerf::MakeCpuNerfTrainer(nerf::DefaultRgbModel(pack->box));
    if (!trainer) return FailWith(absl::InternalError("the default RGB model did not build"));
    nerf::NerfEvaluation e;
    if (std::string error = nerf::TrainAndEvaluate(
            trainer.get(), *pack, nerf::Schedule::OfTotal(*iterations, *rays), {}, &e);
        !error.empty()) {
      return FailWith(absl::InternalError(error));
    }
    doc["cpu"] = ToJson(e);
    doc["cpu_s"] = e.train_s;
    std::printf(
        "cpu_s %.1f (%d iterations x %d rays); held-out PSNR %.2f dB, median depth error %.2f mm "
        "over %lld pixels (%.1f%% opaque)\n",
        e.train_s, *iterations, *rays, e.held_out_psnr_db, 1e3 * e.median_depth_error_m,
        static_cast<long long>(e.scored_pixels), 100 * e.opaque_share);
  }
  if (std::optional<std::string> path = parser.option("cuda-json")) {
    absl::StatusOr<std::string> text = ReadFileBytes(*path);
    if (!text.ok()) return FailWith(text.status());
    nlohmann::json cuda = nlohmann::json::parse(*text, nullptr, false);
    if (cuda.is_discarded() || !cuda.contains("cuda")) {
      return FailWith(absl::InvalidArgumentError(*path + " holds no cuda results"));
    }
    doc["cuda"] = cuda["cuda"];
    doc["cuda_s"] = cuda["cuda"]["train_s"];
    std::printf("cuda_s %.3f (from %s)\n", cuda["cuda"]["train_s"].get<double>(), path->c_str());
  }
  if (std::optional<std::string> json = parser.option("json")) {
    if (absl::Status st = WriteText(*json, doc.dump(2) + "\n"); !st.ok()) return FailWith(st);
  }
  return 0;
}

}  // namespace p2a::bench
