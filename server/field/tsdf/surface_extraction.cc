#include "server/field/tsdf/surface_extraction.h"

#include <algorithm>
#include <cmath>
#include <thread>

namespace p2a {
namespace {

using tsdf::VolumeData;
using tsdf::VoxelIndex;

// Tsdf gradient at a voxel by central differences (one-sided at the volume's faces).
Eigen::Vector3f Gradient(const VolumeData& v, int x, int y, int z) {
  const int n[3] = {v.spec.voxels(0), v.spec.voxels(1), v.spec.voxels(2)};
  const int c[3] = {x, y, z};
  Eigen::Vector3f g;
  for (int a = 0; a < 3; ++a) {
    int lo[3] = {x, y, z}, hi[3] = {x, y, z};
    lo[a] = std::max(0, c[a] - 1);
    hi[a] = std::min(n[a] - 1, c[a] + 1);
    g[a] = v.tsdf[VoxelIndex(v.spec, hi[0], hi[1], hi[2])] -
           v.tsdf[VoxelIndex(v.spec, lo[0], lo[1], lo[2])];
  }
  return g;
}

void ExtractSlab(const VolumeData& v, const SurfaceExtractionOptions& o, int z_begin, int z_end,
                 PointCloud* out) {
  const tsdf::VolumeSpec& s = v.spec;
  const int channels = s.relevancy_channels;
  for (int z = z_begin; z < z_end; ++z) {
    for (int y = 0; y < s.voxels(1); ++y) {
      for (int x = 0; x < s.voxels(0); ++x) {
        const int64_t i = VoxelIndex(s, x, y, z);
        if (v.weight[i] < o.min_weight) continue;
        const float a = v.tsdf[i];
        for (int axis = 0; axis < 3; ++axis) {
          int q[3] = {x, y, z};
          if (++q[axis] >= s.voxels(axis)) continue;
          const int64_t j = VoxelIndex(s, q[0], q[1], q[2]);
          const float b = v.tsdf[j];
          if (v.weight[j] < o.min_weight || (a > 0) == (b > 0)) continue;
          // A jump from +1 to -1 is the back of an unobserved region, not a surface.
          if (std::abs(a - b) > 1.5f) continue;
          const float t = a / (a - b);
          const tsdf::Vec3f c = tsdf::VoxelCentre(s, x, y, z);
          Eigen::Vector3f p(c.x, c.y, c.z);
          p[axis] += t * s.voxel_size_m;
          if ((p.array() < o.crop_min_W.array()).any() ||
              (p.array() > o.crop_max_W.array()).any()) {
            continue;
          }
          out->points.push_back(p);
          Eigen::Vector3f g = (1 - t) * Gradient(v, x, y, z) + t * Gradient(v, q[0], q[1], q[2]);
          out->normals.push_back(g.norm() > 0 ? g.normalized() : Eigen::Vector3f::UnitZ());
          std::array<uint8_t, 3> rgb;
          for (int k = 0; k < 3; ++k) {
            // BGR in the volume, RGB in point clouds.
            rgb[2 - k] = static_cast<uint8_t>(
                std::lround((1 - t) * v.color_bgra[4 * i + k] + t * v.color_bgra[4 * j + k]));
          }
          out->colors_rgb.push_back(rgb);
          for (int ch = 0; ch < channels; ++ch) {
            const float wi = v.relevancy_weight[ch][i] > 0 ? 1 - t : 0;
            const float wj = v.relevancy_weight[ch][j] > 0 ? t : 0;
            const float r =
                wi + wj > 0 ? (wi * v.relevancy[ch][i] + wj * v.relevancy[ch][j]) / (wi + wj) : 0.f;
            out->channels[RelevancyChannelName(ch)].push_back(r);
          }
        }
      }
    }
  }
}

}  // namespace

PointCloud ExtractSurface(const VolumeData& volume, const SurfaceExtractionOptions& options) {
  const int nz = volume.spec.voxels(2);
  const int threads =
      std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1, std::max(1, nz));
  std::vector<PointCloud> parts(threads);
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back(ExtractSlab, std::cref(volume), std::cref(options), nz * t / threads,
                      nz * (t + 1) / threads, &parts[t]);
  }
  for (std::thread& t : pool) t.join();
  PointCloud cloud;
  for (int ch = 0; ch < volume.spec.relevancy_channels; ++ch) {
    cloud.channels[RelevancyChannelName(ch)];
  }
  for (PointCloud& part : parts) {
    cloud.points.insert(cloud.points.end(), part.points.begin(), part.points.end());
    cloud.normals.insert(cloud.normals.end(), part.normals.begin(), part.normals.end());
    cloud.colors_rgb.insert(cloud.colors_rgb.end(), part.colors_rgb.begin(), part.colors_rgb.end());
    for (auto& [name, values] : part.channels) {
      std::vector<float>& all = cloud.channels[name];
      all.insert(all.end(), values.begin(), values.end());
    }
  }
  return cloud;
}

}  // namespace p2a
