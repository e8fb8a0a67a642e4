#include "bench/sim_scan.h"

#include "sim/renderer.h"

namespace p2a::bench {

ScanOptions ScanOptionsFor(const sim::Scenario& scenario, int views) {
  ScanOptions options = ScanOptionsForWorkspace(scenario.scene.workspace_W().min(),
                                                scenario.scene.workspace_W().max());
  options.num_views = views;
  return options;
}

absl::StatusOr<sim::SimulatedScan> RenderScan(const sim::Scenario& scenario, int views,
                                              const sim::ScanNoiseOptions& noise, uint64_t seed) {
  absl::StatusOr<PinholeCamera> camera = D435iColorCamera();
  if (!camera.ok()) return camera.status();
  return sim::RenderScan(scenario, *camera, views, noise, seed);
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
