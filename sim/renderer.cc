#include "sim/renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "absl/strings/str_format.h"
#include "common/geometry/scan_planner.h"
#include "sim/parallel.h"
#include "sim/random.h"
#include "sim/ray_caster.h"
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
               const RayCaster::Hit& hit, const Vector3d& albedo) {
  const PlacedPrimitive& prim = scene.primitives()[hit.primitive];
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

// Rec. 709 luma of a linear RGB albedo.
double Luminance(const Vector3d& rgb) {
  return 0.2126 * rgb.x() + 0.7152 * rgb.y() + 0.0722 * rgb.z();
}

// Salts, so that the new components' draws leave the basic model's per-pixel stream as it was.
constexpr uint64_t kComponentSalt = 0x6433355f65787472ULL;
constexpr uint64_t kFieldSalt = 0x6669656c645f7a7aULL;

// A smooth random field of unit variance: a sum of plane waves of random direction, wavelength
// (half to twice the typical one) and phase. Evaluated through cos(a + b) = cos a cos b -
// sin a sin b, with a per column and b per row, so a pixel costs a few multiply-adds per wave.
class CorrelatedField {
 public:
  CorrelatedField(const DepthNoiseOptions& options, int width, int height)
      : waves_(std::max(1, options.correlated_waves)),
        width_(width),
        height_(height),
        gain_(std::sqrt(2.0 / waves_)) {  // a cosine of random phase has variance 1/2
    Rng rng(HashCombine(options.seed, kFieldSalt));
    const double wavelength = options.correlated_wavelength_px * width / 640.0;
    cos_u_.resize(static_cast<size_t>(waves_) * width);
    sin_u_.resize(cos_u_.size());
    cos_v_.resize(static_cast<size_t>(waves_) * height);
    sin_v_.resize(cos_v_.size());
    for (int k = 0; k < waves_; ++k) {
      const double theta = 2 * M_PI * rng.Uniform();
      const double lambda = wavelength * std::exp(std::log(0.5) + std::log(4.0) * rng.Uniform());
      const double phase = 2 * M_PI * rng.Uniform();
      const double kx = 2 * M_PI * std::cos(theta) / lambda,
                   ky = 2 * M_PI * std::sin(theta) / lambda;
      for (int u = 0; u < width; ++u) {
        cos_u_[k * width + u] = std::cos(kx * u);
        sin_u_[k * width + u] = std::sin(kx * u);
      }
      for (int v = 0; v < height; ++v) {
        cos_v_[k * height + v] = std::cos(ky * v + phase);
        sin_v_[k * height + v] = std::sin(ky * v + phase);
      }
    }
  }

  double operator()(int u, int v) const {
    double sum = 0;
    for (int k = 0; k < waves_; ++k) {
      sum += cos_u_[k * width_ + u] * cos_v_[k * height_ + v] -
             sin_u_[k * width_ + u] * sin_v_[k * height_ + v];
    }
    return gain_ * sum;
  }

 private:
  int waves_, width_, height_;
  double gain_;
  std::vector<double> cos_u_, sin_u_, cos_v_, sin_v_;
};

}  // namespace

DepthNoiseOptions DepthNoiseOptions::D435() {
  DepthNoiseOptions options;
  options.enabled = true;
  options.correlated = true;
  options.flying_pixels = true;
  options.material_holes = true;
  return options;
}

std::string DepthNoiseOptions::Describe() const {
  if (!enabled) return "exact depth";
  std::string text = absl::StrFormat("stereo depth error %.2f px (z^2)", subpixel_px);
  if (correlated) absl::StrAppendFormat(&text, ", correlated %.2f px", correlated_subpixel_px);
  if (flying_pixels) {
    absl::StrAppendFormat(&text, ", flying pixels %.0f%% of edges", 100 * flying_pixel_share);
  }
  if (material_holes) {
    absl::StrAppendFormat(&text, ", holes on dark %.0f%% / shiny %.0f%%",
                          100 * dark_hole_probability, 100 * specular_hole_probability);
  }
  return text;
}

bool LooksSpecular(const SurfaceStyle& style) {
  const Vector3d& c = style.color;
  const double saturation = c.maxCoeff() - c.minCoeff();
  const double luminance = Luminance(c);
  // Bright grey but not white: white is paper, ceramic or plastic, which the D435 sees well.
  return (style.texture == TextureKind::kPlain || style.texture == TextureKind::kSpeckle) &&
         saturation < 0.08 && luminance > 0.6 && luminance < 0.85;
}

double MaterialHoleProbability(const DepthNoiseOptions& options, const SurfaceStyle& style,
                               const Vector3d& albedo) {
  if (!options.material_holes) return 0;
  double p = 0;
  if (Luminance(albedo) < options.dark_albedo) p = options.dark_hole_probability;
  if (LooksSpecular(style)) p = std::max(p, options.specular_hole_probability);
  return p;
}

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
  const bool holes = options.depth_noise.enabled && options.depth_noise.material_holes;
  cv::Mat hole_probability;
  if (holes) hole_probability = cv::Mat(h, w, CV_32FC1, cv::Scalar(0));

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
      const PartInfo& part = scene.parts()[prim.part_index];
      depth[u] = static_cast<float>(hit.t);
      labels[u] = static_cast<uint16_t>(part.label);
      if (!color && !holes) continue;
      const Vector3d albedo = SurfaceAlbedo(part.style, prim.shape, hit.p_P, hit.n_P);
      if (color) color[u] = ToBgr(Shade(scene, caster, d_W, hit, albedo));
      if (holes) {
        hole_probability.ptr<float>(v)[u] =
            static_cast<float>(MaterialHoleProbability(options.depth_noise, part.style, albedo));
      }
    }
  });
  if (options.depth_noise.enabled) {
    ApplyDepthNoise(options.depth_noise, camera.fx(), &view.depth, hole_probability);
  }
  return view;
}

void ApplyDepthNoise(const DepthNoiseOptions& options, double fx, cv::Mat* depth,
                     const cv::Mat& hole_probability) {
  const cv::Mat clean = depth->clone();
  const int w = clean.cols, h = clean.rows;
  const double sigma_per_z2 = options.subpixel_px / (fx * options.baseline_m);
  const double correlated_per_z2 = options.correlated_subpixel_px / (fx * options.baseline_m);
  std::optional<CorrelatedField> field;
  if (options.correlated) field.emplace(options, w, h);
  const bool holes = !hole_probability.empty();
  const uint64_t component_seed = HashCombine(options.seed, kComponentSalt);
  for (int v = 0; v < h; ++v) {
    const float* in = clean.ptr<float>(v);
    float* out = depth->ptr<float>(v);
    for (int u = 0; u < w; ++u) {
      const double z = in[u];
      if (z <= 0) continue;
      const uint64_t pixel = static_cast<uint64_t>(v) * w + u;
      Rng rng(HashCombine(options.seed, pixel));
      Rng component_rng(HashCombine(component_seed, pixel));
      bool edge = false;
      // The valid neighbour across the largest depth jump, where one is over edge_jump_m.
      double z_across = 0, jump = options.edge_jump_m;
      for (auto [du, dv] : {std::pair{-1, 0}, std::pair{1, 0}, std::pair{0, -1}, std::pair{0, 1}}) {
        const int uu = u + du, vv = v + dv;
        if (uu < 0 || vv < 0 || uu >= w || vv >= h) continue;
        const float zn = clean.at<float>(vv, uu);
        if (zn <= 0 || std::abs(zn - z) > options.edge_jump_m) edge = true;
        if (zn > 0 && std::abs(zn - z) > jump) {
          z_across = zn;
          jump = std::abs(zn - z);
        }
      }
      if (edge && options.flying_pixels && z_across > 0 &&
          component_rng.Bernoulli(options.flying_pixel_share)) {
        // Kept strictly between the two surfaces, as a window straddling both would match.
        const double t = 0.1 + 0.8 * component_rng.Uniform();
        out[u] = static_cast<float>(z + t * (z_across - z));
        continue;
      }
      const double drop = rng.Uniform();
      if ((edge && drop < options.edge_dropout) || rng.Uniform() < options.random_dropout) {
        out[u] = 0;
        continue;
      }
      if (holes && component_rng.Uniform() < hole_probability.at<float>(v, u)) {
        out[u] = 0;
        continue;
      }
      double error = rng.Normal() * sigma_per_z2 * z * z;
      if (field) error += (*field)(u, v) * correlated_per_z2 * z * z;
      out[u] = static_cast<float>(z + error);
    }
  }
}

absl::StatusOr<SimulatedScan> RenderScan(const Scenario& scenario, const PinholeCamera& camera,
                                         int views, const ScanNoiseOptions& noise, uint64_t seed) {
  ScanOptions scan = ScanOptionsForWorkspace(scenario.scene.workspace_W().min(),
                                             scenario.scene.workspace_W().max());
  scan.num_views = views;
  absl::StatusOr<std::vector<CameraPose>> poses = PlanScan(scan);
  if (!poses.ok()) return poses.status();
  PoseNoiseOptions pose_noise = noise.pose;
  pose_noise.seed = seed;
  SimulatedScan out;
  for (size_t i = 0; i < poses->size(); ++i) {
    RenderOptions options;
    options.depth_noise = noise.depth;
    options.depth_noise.seed = seed + i;
    absl::StatusOr<RenderedView> view = Render(scenario.scene, camera, (*poses)[i], options);
    if (!view.ok()) return view.status();
    PosedFrame frame;
    frame.id = absl::StrFormat("%s_%02d", scenario.name(), i);
    frame.color = view->color;
    frame.depth = view->depth;
    frame.camera = camera;
    frame.pose = ReportedCameraPose((*poses)[i], static_cast<int>(i), pose_noise);
    out.frames.push_back(std::move(frame));
    out.true_poses.push_back((*poses)[i]);
  }
  return out;
}

}  // namespace p2a::sim
