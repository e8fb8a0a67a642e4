#include "bench/sim_scan.h"

#include "absl/strings/str_format.h"
#include "sim/renderer.h"

namespace p2a::bench {

sim::ScanOptions ScanOptionsFor(const sim::Scenario& scenario, int views) {
  sim::ScanOptions options = sim::ScanOptionsForWorkspace(scenario.scene.workspace_W().min(),
                                                          scenario.scene.workspace_W().max());
  options.num_views = views;
  return options;
}

absl::StatusOr<std::vector<PosedFrame>> RenderScan(const sim::Scenario& scenario, int views,
                                                   bool depth_noise, uint64_t seed) {
  absl::StatusOr<PinholeCamera> camera = sim::D435iColorCamera();
  if (!camera.ok()) return camera.status();
  absl::StatusOr<std::vector<CameraPose>> scan = sim::PlanScan(ScanOptionsFor(scenario, views));
  if (!scan.ok()) return scan.status();
  std::vector<PosedFrame> frames;
  for (size_t i = 0; i < scan->size(); ++i) {
    sim::RenderOptions options;
    options.depth_noise.enabled = depth_noise;
    options.depth_noise.seed = seed + i;
    absl::StatusOr<sim::RenderedView> view =
        sim::Render(scenario.scene, *camera, (*scan)[i], options);
    if (!view.ok()) return view.status();
    PosedFrame frame;
    frame.id = absl::StrFormat("%s_%02d", scenario.name(), i);
    frame.color = view->color;
    frame.depth = view->depth;
    frame.camera = *camera;
    frame.pose = (*scan)[i];
    frames.push_back(std::move(frame));
  }
  return frames;
}

nerf::PackedView PackColourView(const cv::Mat& bgr, const PinholeCamera& camera,
                                const CameraPose& pose) {
  nerf::PackedView v;
  v.camera = camera.intrinsics();
  v.X_WC = pose.X_WC().ToKernel();
  v.rgb.resize(3 * bgr.total());
  for (size_t i = 0; i < bgr.total(); ++i) {
    for (int k = 0; k < 3; ++k) v.rgb[3 * i + k] = bgr.data[3 * i + 2 - k];
  }
  return v;
}

}  // namespace p2a::bench
