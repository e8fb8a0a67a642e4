#include "sim/renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_format.h"
#include "sim/parallel.h"
#include "sim/random.h"
#include "sim/ray_caster.h"
#include "sim/scan_planner.h"
#include "sim/texture.h"

namespace p2a::sim {
namespace {

using Eigen::Vector3d;

cv::Vec3b ToBgr(const Vector3d& rgb) {
  auto byte = [](double v) {
    return static_cast<uint8_t>(std::clamp(std::lround(v * 255.0), 0L, 255L));
  };
  return cv::Vec3b(byte(rgb.z()), byte(rgb.y()), byte(rgb.x()));
}

Vector3d Shade(const SceneModel& scene, const RayCaster& caster, const Vector3d& d_W,
               const RayCaster::Hit& hit) {
  const PlacedPrimitive& prim = scene.primitives()[hit.primitive];
  const PartInfo& part = scene.parts()[prim.part_index];
  const Vector3d albedo = SurfaceAlbedo(part.style, prim.shape, hit.p_P, hit.n_P);
  Vector3d n_W = prim.X_WP.rotation() * hit.n_P;
  if (n_W.dot(d_W) > 0) n_W = -n_W;  // seen from inside: light the face that is seen
  const LightInfo& light = scene.light();
  double lambert = std::max(0.0, n_W.dot(light.direction_W));
  if (lambert > 0 && light.shadows) {
    const Vector3d p_W = prim.X_WP * hit.p_P + 1e-5 * n_W;
    if (caster.Any(p_W, light.direction_W, 0, std::numeric_limits<double>::infinity())) {
      lambert = 0;
    }
  }
  return albedo * (light.ambient + light.diffuse * lambert);
}

}  // namespace

absl::StatusOr<RenderedView> Render(const SceneModel& scene, const PinholeCamera& camera,
                                    const CameraPose& pose, const RenderOptions& options) {
  if (options.only_label < 0 || options.only_label >= scene.num_labels()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("RenderOptions.only_label must lie in [0, %d) for scene \"%s\", got %d",
                        scene.num_labels(), scene.name(), options.only_label));
  }
  if (camera.width() <= 0 || camera.height() <= 0) {
    return absl::InvalidArgumentError(absl::StrFormat("camera size must be positive, got %dx%d",
                                                      camera.width(), camera.height()));
  }
  const int w = camera.width(), h = camera.height();
  RenderedView view;
  view.depth = cv::Mat(h, w, CV_32FC1);
  view.labels = cv::Mat(h, w, CV_16UC1);
  if (options.color) view.color = cv::Mat(h, w, CV_8UC3);
  const RayCaster caster(scene, options.only_label);
  const Eigen::Matrix3d R_WC = pose.X_WC().rotation();
  const Vector3d o_W = pose.position_W();
  const kernels::CameraIntrinsics& k = camera.intrinsics();
  const cv::Vec3b background = ToBgr(scene.background());

  ParallelRows(h, options.threads, [&](int v) {
    float* depth = view.depth.ptr<float>(v);
    uint16_t* labels = view.labels.ptr<uint16_t>(v);
    cv::Vec3b* color = options.color ? view.color.ptr<cv::Vec3b>(v) : nullptr;
    for (int u = 0; u < w; ++u) {
      // A camera ray with z = 1, so that the ray parameter of a hit is its z-depth.
      const kernels::Vec3f r =
          kernels::UnprojectPixel(k, static_cast<float>(u), static_cast<float>(v), 1.f);
      const Vector3d d_W = R_WC * Vector3d(r.x, r.y, r.z);
      RayCaster::Hit hit;
      if (!caster.Closest(o_W, d_W, 0, std::numeric_limits<double>::infinity(), &hit)) {
        depth[u] = 0;
        labels[u] = 0;
        if (color) color[u] = background;
        continue;
      }
      const PlacedPrimitive& prim = scene.primitives()[hit.primitive];
      depth[u] = static_cast<float>(hit.t);
      labels[u] = static_cast<uint16_t>(scene.parts()[prim.part_index].label);
      if (color) color[u] = ToBgr(Shade(scene, caster, d_W, hit));
    }
  });
  if (options.depth_noise.enabled) ApplyDepthNoise(options.depth_noise, camera.fx(), &view.depth);
  return view;
}

void ApplyDepthNoise(const DepthNoiseOptions& options, double fx, cv::Mat* depth) {
  const cv::Mat clean = depth->clone();
  const int w = clean.cols, h = clean.rows;
  const double sigma_per_z2 = options.subpixel_px / (fx * options.baseline_m);
  for (int v = 0; v < h; ++v) {
    const float* in = clean.ptr<float>(v);
    float* out = depth->ptr<float>(v);
    for (int u = 0; u < w; ++u) {
      const double z = in[u];
      if (z <= 0) continue;
      Rng rng(HashCombine(options.seed, static_cast<uint64_t>(v) * w + u));
      bool edge = false;
      for (auto [du, dv] : {std::pair{-1, 0}, std::pair{1, 0}, std::pair{0, -1}, std::pair{0, 1}}) {
        const int uu = u + du, vv = v + dv;
        if (uu < 0 || vv < 0 || uu >= w || vv >= h) continue;
        const float zn = clean.at<float>(vv, uu);
        if (zn <= 0 || std::abs(zn - z) > options.edge_jump_m) edge = true;
      }
      const double drop = rng.Uniform();
      if ((edge && drop < options.edge_dropout) || rng.Uniform() < options.random_dropout) {
        out[u] = 0;
        continue;
      }
      out[u] = static_cast<float>(z + rng.Normal() * sigma_per_z2 * z * z);
    }
  }
}

absl::StatusOr<std::vector<PosedFrame>> RenderScan(const Scenario& scenario,
                                                   const PinholeCamera& camera, int views,
                                                   bool depth_noise, uint64_t seed) {
  ScanOptions scan = ScanOptionsForWorkspace(scenario.scene.workspace_W().min(),
                                             scenario.scene.workspace_W().max());
  scan.num_views = views;
  absl::StatusOr<std::vector<CameraPose>> poses = PlanScan(scan);
  if (!poses.ok()) return poses.status();
  std::vector<PosedFrame> frames;
  for (size_t i = 0; i < poses->size(); ++i) {
    RenderOptions options;
    options.depth_noise.enabled = depth_noise;
    options.depth_noise.seed = seed + i;
    absl::StatusOr<RenderedView> view = Render(scenario.scene, camera, (*poses)[i], options);
    if (!view.ok()) return view.status();
    PosedFrame frame;
    frame.id = absl::StrFormat("%s_%02d", scenario.name(), i);
    frame.color = view->color;
    frame.depth = view->depth;
    frame.camera = camera;
    frame.pose = (*poses)[i];
    frames.push_back(std::move(frame));
  }
  return frames;
}

}  // namespace p2a::sim
