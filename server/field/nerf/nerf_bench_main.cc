// p2a-nerf-bench: times RGB-field training (the paper's 300 iterations at 4096 rays per batch) on
// a synthetic scene, on the CPU and, where present, CUDA. The scene is rendered here analytically
// (a textured sphere on a textured floor, 24 views on a cap), so the binary needs no data and only
// the standard library (and CUDA): it runs on the GPU machine as built here.
// Usage: p2a-nerf-bench [--device cpu|cuda|both] [--iterations N] [--rays N] [--model full|small]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "server/field/nerf/nerf_trainer.h"

#if defined(P2A_WITH_CUDA)
#include <cuda_runtime.h>
#endif

namespace p2a::nerf {
namespace {

struct View {
  CameraIntrinsics camera;
  Pose34f X_WC;
  std::vector<uint8_t> rgb;
};

Vec3f Cross(Vec3f a, Vec3f b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
Vec3f Unit(Vec3f a) { return (1.f / kernels::Norm(a)) * a; }

// A camera at `eye` looking at the origin, image up towards +z (OpenCV axes: x right, y down).
Pose34f LookAtOrigin(Vec3f eye) {
  const Vec3f z = Unit(-1.f * eye);
  const Vec3f x = Unit(Cross(z, {0, 0, 1}));
  const Vec3f y = Cross(z, x);
  Pose34f X_WC;
  const float r[9] = {x.x, y.x, z.x, x.y, y.y, z.y, x.z, y.z, z.z};
  for (int i = 0; i < 9; ++i) X_WC.r[i] = r[i];
  X_WC.t[0] = eye.x;
  X_WC.t[1] = eye.y;
  X_WC.t[2] = eye.z;
  return X_WC;
}

// Colour of the scene along a ray: a sphere (radius 0.2 at (0, 0, 0.2)) with a smooth 3D pattern
// over a floor z = 0 (|x|, |y| < 0.5) with checks; grey beyond.
void Shade(Vec3f o, Vec3f d, uint8_t* rgb) {
  const Vec3f c = {0, 0, 0.2f};
  const Vec3f oc = o - c;
  const float b = kernels::Dot(oc, d), q = kernels::Dot(oc, oc) - 0.04f, disc = b * b - q;
  float col[3] = {0.5f, 0.5f, 0.5f};
  float t_floor = d.z < 0.f ? -o.z / d.z : 1e30f;
  const float t_sphere = disc > 0.f ? -b - std::sqrt(disc) : 1e30f;
  if (t_sphere > 0.f && t_sphere < t_floor) {
    const Vec3f p = o + t_sphere * d;
    col[0] = 0.5f + 0.4f * std::sin(40.f * p.x);
    col[1] = 0.5f + 0.4f * std::sin(40.f * p.y + 1.f);
    col[2] = 0.5f + 0.4f * std::sin(40.f * p.z + 2.f);
  } else if (t_floor < 1e29f) {
    const Vec3f p = o + t_floor * d;
    if (std::fabs(p.x) < 0.5f && std::fabs(p.y) < 0.5f) {
      const int check =
          (static_cast<int>(std::floor(p.x / 0.05f)) + static_cast<int>(std::floor(p.y / 0.05f))) &
          1;
      col[0] = check ? 0.8f : 0.2f;
      col[1] = check ? 0.6f : 0.3f;
      col[2] = check ? 0.3f : 0.7f;
    }
  }
  for (int k = 0; k < 3; ++k) rgb[k] = static_cast<uint8_t>(255.f * col[k] + 0.5f);
}

std::vector<View> MakeViews(int count, int width, int height) {
  std::vector<View> views;
  for (int i = 0; i < count; ++i) {
    const float az = 2.f * 3.14159265f * i / count, el = 0.5f + 0.4f * (i % 3) / 2.f;
    const Vec3f eye = {1.2f * std::cos(el) * std::cos(az), 1.2f * std::cos(el) * std::sin(az),
                       1.2f * std::sin(el)};
    View v;
    v.camera.width = width;
    v.camera.height = height;
    v.camera.fx = v.camera.fy = 0.9f * width;
    v.camera.cx = 0.5f * (width - 1);
    v.camera.cy = 0.5f * (height - 1);
    v.X_WC = LookAtOrigin(eye);
    v.rgb.resize(3 * width * height);
    for (int p = 0; p < width * height; ++p) {
      RayDesc ray;
      PixelRay(v.camera, v.X_WC, static_cast<float>(p % width), static_cast<float>(p / width),
               &ray);
      Shade(ray.o, ray.d, v.rgb.data() + 3 * p);
    }
    views.push_back(std::move(v));
  }
  return views;
}

int Run(const char* name, std::unique_ptr<NerfTrainer> t, const std::vector<View>& views,
        int iterations, int rays) {
  if (!t) {
    std::printf("%s: not available\n", name);
    return 1;
  }
  for (const View& v : views) {
    if (t->AddView(v.camera, v.X_WC, v.rgb.data()) < 0) return 1;
  }
  StepOptions options;
  options.rays = rays;
  StepStats stats;
  const bool cuda = std::strcmp(name, "cuda") == 0;
  const auto start = std::chrono::steady_clock::now();
  int64_t samples = 0;
  for (int i = 0; i < iterations; ++i) {
    if (!t->Step(options, i + 1 == iterations ? &stats : nullptr)) {
      std::printf("%s: step %d failed\n", name, i);
      return 1;
    }
  }
#if defined(P2A_WITH_CUDA)
  if (cuda) cudaDeviceSynchronize();
#endif
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  samples = stats.samples;
  // Training-view PSNR of the first four views (a check that it trained, not a quality claim).
  double se = 0, n = 0;
  for (int v = 0; v < 4 && v < static_cast<int>(views.size()); ++v) {
    RenderResult r;
    if (!t->Render({views[v].camera, views[v].X_WC, 1}, &r)) return 1;
    for (size_t i = 0; i < r.rgb.size(); ++i) {
      const double e = std::fmin(1.0, std::fmax(0.0, r.rgb[i])) - views[v].rgb[i] / 255.0;
      se += e * e;
      n += 1;
    }
  }
  std::printf(
      "%s_s %.3f (%d iterations x %d rays, last batch %lld samples, loss %.5f, "
      "occupied %.1f%%, training-view PSNR %.2f dB)\n",
      name, s, iterations, rays, static_cast<long long>(samples), stats.loss_rgb,
      100 * t->OccupiedFraction(), -10 * std::log10(se / n));
  return 0;
}

int Main(int argc, char** argv) {
  std::string device = "both", model = "full";
  int iterations = 300, rays = 4096, size = 128;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--device")
      device = argv[i + 1];
    else if (a == "--iterations")
      iterations = std::atoi(argv[i + 1]);
    else if (a == "--rays")
      rays = std::atoi(argv[i + 1]);
    else if (a == "--model")
      model = argv[i + 1];
    else if (a == "--size")
      size = std::atoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  const std::vector<View> views = MakeViews(24, size, size);
  NerfConfig c;
  c.model = model == "small" ? ModelSize::kSmall : ModelSize::kFull;
  c.box = {{-0.5f, -0.5f, -0.05f}, {0.5f, 0.5f, 0.45f}};
  c.log2_table = 19;
  c.finest_cell_m = 0.002f;
  c.steps_per_diagonal = 512;
  c.step_density = 0.05f;
  for (float& b : c.background) b = 0.5f;
  int rc = 0;
  if (device == "cpu" || device == "both") {
    rc |= Run("cpu", MakeCpuNerfTrainer(c), views, iterations, rays);
  }
  if (device == "cuda" || device == "both") {
    rc |= Run("cuda", MakeCudaNerfTrainer(c), views, iterations, rays);
  }
  return rc;
}

}  // namespace
}  // namespace p2a::nerf

int main(int argc, char** argv) { return p2a::nerf::Main(argc, argv); }
