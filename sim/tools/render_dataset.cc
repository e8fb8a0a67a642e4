#include "sim/tools/render_dataset.h"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_format.h"
#include "common/geometry/scan_planner.h"
#include "common/io/image_codec.h"
#include "common/io/nerfstudio.h"
#include "sim/random.h"
#include "sim/renderer.h"

namespace p2a::sim {

absl::StatusOr<RenderedScan> RenderScan(const Scenario& scenario,
                                        const ScanRenderOptions& options) {
  absl::StatusOr<PinholeCamera> camera = D435iColorCamera(options.width, options.height);
  if (!camera.ok()) return camera.status();
  ScanOptions scan = ScanOptionsForWorkspace(scenario.scene.workspace_W().min(),
                                             scenario.scene.workspace_W().max());
  scan.num_views = options.views;
  absl::StatusOr<std::vector<CameraPose>> poses =
      options.held_out ? PlanEvaluationViews(scan) : PlanScan(scan);
  if (!poses.ok()) return poses.status();
  RenderedScan out;
  for (size_t i = 0; i < poses->size(); ++i) {
    RenderOptions render;
    render.depth_noise.enabled = options.depth_noise;
    render.depth_noise.seed = HashCombine(options.seed, i);  // a new noise draw per view
    absl::StatusOr<RenderedView> view = Render(scenario.scene, *camera, (*poses)[i], render);
    if (!view.ok()) return view.status();
    PosedFrame frame;
    frame.id = absl::StrFormat("frame_%04d", i);
    frame.color = view->color;
    frame.depth = view->depth;
    frame.camera = *camera;
    frame.pose = (*poses)[i];
    frame.timestamp_s = 0.5 * i;  // a wrist scan takes about half a second per view
    out.frames.push_back(std::move(frame));
    out.labels.push_back(view->labels);
  }
  return out;
}

absl::Status WriteScanDataset(const Scenario& scenario, const RenderedScan& scan,
                              const std::filesystem::path& dir) {
  if (absl::Status s = WriteNerfstudioDataset(scan.frames, dir); !s.ok()) return s;
  std::error_code error;
  std::filesystem::create_directories(dir / "labels", error);
  if (error) {
    return absl::InternalError(
        absl::StrFormat("cannot create %s: %s", (dir / "labels").string(), error.message()));
  }
  nlohmann::json labels = nlohmann::json::array();
  for (const PartInfo& part : scenario.scene.parts()) {
    labels.push_back({{"id", part.label},
                      {"name", part.full_name},
                      {"object", part.object_name},
                      {"part", part.part_name}});
  }
  nlohmann::json frames = nlohmann::json::array();
  for (size_t i = 0; i < scan.frames.size(); ++i) {
    const std::string file = "labels/" + scan.frames[i].id + ".png";
    std::vector<uint8_t> png;
    if (!cv::imencode(".png", scan.labels[i], png)) {
      return absl::InternalError("cannot encode label image " + file);
    }
    if (absl::Status s = WriteFileBytes(
            dir / file, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
        !s.ok()) {
      return s;
    }
    frames.push_back({{"id", scan.frames[i].id}, {"labels_file", file}});
  }
  nlohmann::json prompts = nlohmann::json::array();
  for (const Prompt& p : scenario.prompts) {
    prompts.push_back({{"id", p.id},
                       {"text", p.text},
                       {"category", std::string(CategoryName(p.category))},
                       {"targets", p.targets},
                       {"confusers", p.confusers}});
  }
  const nlohmann::json doc = {{"scenario", scenario.name()},
                              {"background_label", 0},
                              {"labels", labels},
                              {"frames", frames},
                              {"prompts", prompts}};
  if (absl::Status s = WriteFileBytes(dir / "labels.json", doc.dump(1) + "\n"); !s.ok()) return s;
  return WriteFileBytes(dir / "scenario.json", ScenarioToJson(scenario));
}

}  // namespace p2a::sim
