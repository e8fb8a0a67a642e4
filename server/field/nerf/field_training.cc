#include "server/field/nerf/field_training.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "common/io/binary_stream.h"

namespace p2a::nerf {
namespace {

constexpr char kCloudMagic[8] = {'P', '2', 'A', 'S', 'U', 'R', 'F', '4'};

bool Inside(const Box& box, Vec3f p) {
  return p.x >= box.lo.x && p.y >= box.lo.y && p.z >= box.lo.z && p.x <= box.hi.x &&
         p.y <= box.hi.y && p.z <= box.hi.z;
}

// A view's depth on its stride grid, read back from the view's own cloud points (0 = none).
struct DepthMap {
  CameraIntrinsics camera;
  Pose34f X_CW;
  float stride = 1.f;
  int width = 0, height = 0;
  std::vector<float> z;
  // The grid cell and camera z of p_W; false outside the view.
  bool Cell(Vec3f p_W, int* x, int* y, float* z_C) const {
    const Vec3f p_C = kernels::Apply(X_CW, p_W);
    float u = 0.f, v = 0.f;
    if (!kernels::ProjectPoint(camera, p_C, &u, &v)) return false;
    *x = static_cast<int>(std::lround(u / stride));
    *y = static_cast<int>(std::lround(v / stride));
    *z_C = p_C.z;
    return *x >= 0 && *y >= 0 && *x < width && *y < height;
  }
};

}  // namespace

Schedule Schedule::OfTotal(int iterations, int rays) {
  Schedule s;
  s.geometry_iterations = iterations * 2 / 3;
  s.joint_iterations = iterations - s.geometry_iterations;
  s.rays = rays;
  return s;
}

bool TrainOnSchedule(NerfTrainer* trainer, const Schedule& schedule, int iterations, bool relevancy,
                     StepStats* stats) {
  const int steps = std::min(iterations, schedule.total() - trainer->iteration());
  for (int i = 0; i < steps; ++i) {
    StepOptions step;
    step.rays = schedule.rays;
    step.geometry = true;
    step.relevancy = relevancy && trainer->iteration() >= schedule.geometry_iterations;
    // Statistics of the last step only: on a device, reading them back waits for it.
    if (!trainer->Step(step, i + 1 == steps ? stats : nullptr)) return false;
  }
  return true;
}

bool TrainRelevancyOnly(NerfTrainer* trainer, int rays, int iterations, StepStats* stats) {
  for (int i = 0; i < iterations; ++i) {
    StepOptions step;
    step.rays = rays;
    step.geometry = false;
    step.relevancy = true;
    if (!trainer->Step(step, i + 1 == iterations ? stats : nullptr)) return false;
  }
  return true;
}

bool RenderSurface(NerfTrainer* trainer, const std::vector<SurfaceView>& views,
                   const SurfaceOptions& options, const Box& crop, SurfaceCloud* out) {
  *out = SurfaceCloud{};
  const int stride = options.stride;
  for (size_t v = 0; v < views.size(); ++v) {
    RenderResult r;
    if (!trainer->Render({views[v].camera, views[v].X_WC, stride}, &r)) return false;
    for (int y = 0; y < r.height; ++y) {
      for (int x = 0; x < r.width; ++x) {
        const int i = y * r.width + x;
        if (r.opacity[i] < options.min_opacity || r.depth_z[i] <= 0.f) continue;
        const Vec3f p_W = kernels::Apply(
            views[v].X_WC, kernels::UnprojectPixel(views[v].camera, static_cast<float>(x * stride),
                                                   static_cast<float>(y * stride), r.depth_z[i]));
        if (!Inside(crop, p_W)) continue;
        out->points_W.push_back(p_W);
        for (int k = 0; k < 3; ++k) {
          out->rgb.push_back(
              static_cast<uint8_t>(std::clamp(r.rgb[3 * i + k], 0.f, 1.f) * 255.f + 0.5f));
        }
        out->view.push_back(static_cast<int32_t>(v));
      }
    }
  }
  DropFloaters(views, options, out);
  return trainer->QueryRelevancy(out->points_W, &out->relevancy);
}

size_t DropFloaters(const std::vector<SurfaceView>& views, const SurfaceOptions& options,
                    SurfaceCloud* cloud) {
  if (options.floater_views <= 0 || cloud->size() == 0) return 0;
  const int stride = std::max(1, options.stride);
  std::vector<DepthMap> maps(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    DepthMap& m = maps[v];
    m.camera = views[v].camera;
    m.X_CW = kernels::Inverse(views[v].X_WC);
    m.stride = static_cast<float>(stride);
    m.width = (m.camera.width + stride - 1) / stride;
    m.height = (m.camera.height + stride - 1) / stride;
    m.z.assign(static_cast<size_t>(m.width) * m.height, 0.f);
  }
  const size_t n = cloud->size();
  for (size_t i = 0; i < n; ++i) {
    const int v = cloud->view[i];
    if (v < 0 || v >= static_cast<int>(maps.size())) continue;
    int x = 0, y = 0;
    float z = 0.f;
    if (!maps[v].Cell(cloud->points_W[i], &x, &y, &z)) continue;
    float& cell = maps[v].z[static_cast<size_t>(y) * maps[v].width + x];
    cell = cell > 0.f ? std::min(cell, z) : z;
  }
  std::vector<uint8_t> keep(n, 1);
  for (size_t i = 0; i < n; ++i) {
    int seen_through = 0;
    for (size_t u = 0; u < maps.size() && seen_through < options.floater_views; ++u) {
      if (static_cast<int>(u) == cloud->view[i]) continue;
      const DepthMap& m = maps[u];
      int x = 0, y = 0;
      float z = 0.f;
      if (!m.Cell(cloud->points_W[i], &x, &y, &z)) continue;
      // The nearest surface around the projection: an edge point is not in front of itself.
      float nearest = 0.f;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int cx = x + dx, cy = y + dy;
          if (cx < 0 || cy < 0 || cx >= m.width || cy >= m.height) continue;
          const float d = m.z[static_cast<size_t>(cy) * m.width + cx];
          if (d > 0.f && (nearest == 0.f || d < nearest)) nearest = d;
        }
      }
      if (nearest > 0.f && z < nearest - options.floater_margin_m) ++seen_through;
    }
    keep[i] = seen_through < options.floater_views;
  }
  const bool with_relevancy = cloud->relevancy.size() == n * kRelChannels;
  size_t kept = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!keep[i]) continue;
    cloud->points_W[kept] = cloud->points_W[i];
    std::memmove(&cloud->rgb[3 * kept], &cloud->rgb[3 * i], 3);
    cloud->view[kept] = cloud->view[i];
    if (with_relevancy) {
      std::memmove(&cloud->relevancy[kept * kRelChannels], &cloud->relevancy[i * kRelChannels],
                   kRelChannels * sizeof(float));
    }
    ++kept;
  }
  cloud->points_W.resize(kept);
  cloud->rgb.resize(3 * kept);
  cloud->view.resize(kept);
  if (with_relevancy) cloud->relevancy.resize(kept * kRelChannels);
  return n - kept;
}

std::string WriteSurfaceCloud(const SurfaceCloud& cloud, int channels, const std::string& path) {
  if (channels < 0 || channels > kRelChannels) return "channels out of [0, kRelChannels]";
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return "cannot write " + path;
  const size_t n = cloud.size();
  // Each channel in 1/255 of its own peak: a relevancy head's values can all lie far below 1.
  std::vector<float> peak(channels, 0.f);
  for (size_t i = 0; i < n; ++i) {
    for (int c = 0; c < channels; ++c) {
      peak[c] = std::max(peak[c], cloud.relevancy[i * kRelChannels + c]);
    }
  }
  std::vector<uint16_t> views(n);
  std::vector<uint8_t> relevancy(n * channels);
  for (size_t i = 0; i < n; ++i) {
    views[i] = static_cast<uint16_t>(std::clamp(cloud.view[i], 0, 65535));
    for (int c = 0; c < channels; ++c) {
      const float r = peak[c] > 0.f ? cloud.relevancy[i * kRelChannels + c] / peak[c] : 0.f;
      relevancy[i * channels + c] = static_cast<uint8_t>(std::clamp(r, 0.f, 1.f) * 255.f + 0.5f);
    }
  }
  out.write(kCloudMagic, sizeof(kCloudMagic));
  binary::Write(out, static_cast<uint64_t>(n));
  binary::Write(out, static_cast<uint8_t>(channels));
  binary::WriteVector(out, peak);
  binary::WriteVector(out, cloud.points_W);
  binary::WriteVector(out, cloud.rgb);
  binary::WriteVector(out, views);
  binary::WriteVector(out, relevancy);
  return out ? "" : "error writing " + path;
}

std::string ReadSurfaceCloud(const std::string& path, SurfaceCloud* cloud) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "cannot open " + path;
  char magic[sizeof(kCloudMagic)];
  if (!in.read(magic, sizeof(magic)) || std::memcmp(magic, kCloudMagic, sizeof(magic)) != 0) {
    return path + " is not a surface cloud of this version (p2a-nerf-bench --clouds writes them)";
  }
  uint64_t n = 0;
  uint8_t channels = 0;
  std::vector<float> peak;
  std::vector<uint16_t> views;
  std::vector<uint8_t> relevancy;
  if (!binary::Read(in, &n) || n > (uint64_t{1} << 28) || !binary::Read(in, &channels) ||
      channels > kRelChannels || !binary::ReadVector(in, channels, &peak) ||
      !binary::ReadVector(in, n, &cloud->points_W) || !binary::ReadVector(in, 3 * n, &cloud->rgb) ||
      !binary::ReadVector(in, n, &views) || !binary::ReadVector(in, n * channels, &relevancy)) {
    return path + ": truncated or corrupt surface cloud";
  }
  cloud->view.assign(views.begin(), views.end());
  cloud->relevancy.assign(n * kRelChannels, 0.f);
  for (size_t i = 0; i < n; ++i) {
    for (int c = 0; c < channels; ++c) {
      cloud->relevancy[i * kRelChannels + c] = relevancy[i * channels + c] / 255.f * peak[c];
    }
  }
  return "";
}

}  // namespace p2a::nerf
