// Fusion of real captures: the extracted surface must agree with the input depth maps.
#include "server/field/tsdf/surface_extraction.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/io/dataset.h"
#include "common/io/ply.h"
#include "common/testing/test_data.h"

namespace p2a {
namespace {

// A volume over the 2nd..98th percentile box of the first frame's points, padded.
tsdf::VolumeSpec SpecAround(const PosedFrame& frame, float voxel_m, float truncation_m,
                            float max_depth_m) {
  std::vector<float> xs, ys, zs;
  for (int v = 0; v < frame.depth.rows; v += 4) {
    for (int u = 0; u < frame.depth.cols; u += 4) {
      const float d = frame.depth.at<float>(v, u);
      if (!(d > 0 && d < max_depth_m)) continue;
      const Eigen::Vector3d p = frame.pose.CameraToWorld(frame.camera.Unproject({u, v}, d));
      xs.push_back(p.x());
      ys.push_back(p.y());
      zs.push_back(p.z());
    }
  }
  auto pct = [](std::vector<float> v, double q) {
    std::nth_element(v.begin(), v.begin() + static_cast<size_t>(q * (v.size() - 1)), v.end());
    return v[static_cast<size_t>(q * (v.size() - 1))];
  };
  tsdf::VolumeSpec spec;
  spec.voxel_size_m = voxel_m;
  spec.truncation_m = truncation_m;
  spec.max_depth_m = max_depth_m;
  const float pad = 0.05f;
  const float lo[3] = {pct(xs, 0.02) - pad, pct(ys, 0.02) - pad, pct(zs, 0.02) - pad};
  const float hi[3] = {pct(xs, 0.98) + pad, pct(ys, 0.98) + pad, pct(zs, 0.98) + pad};
  spec.origin_W = {lo[0], lo[1], lo[2]};
  for (int a = 0; a < 3; ++a) {
    spec.blocks[a] = static_cast<int>(std::ceil((hi[a] - lo[a]) / (voxel_m * tsdf::kBlockSide)));
  }
  return spec;
}

tsdf::FusionFrame AsFusionFrame(const PosedFrame& f) {
  return {f.depth.ptr<float>(), f.color.ptr<uint8_t>(), f.camera.intrinsics(),
          f.pose.X_CW().ToKernel()};
}

// Median |z_cloud - z_depth| over pixels where the rendered cloud and the depth both exist. Each
// point is splatted as a square of its voxel's footprint, so that gaps between points do not let
// hidden surfaces through.
double MedianDepthAgreement(const PointCloud& cloud, const PosedFrame& f, float voxel_m) {
  cv::Mat zbuffer(f.depth.size(), CV_32FC1, cv::Scalar(0));
  for (const Eigen::Vector3f& p : cloud.points) {
    const Eigen::Vector3d p_C = f.pose.WorldToCamera(p.cast<double>());
    const std::optional<Eigen::Vector2d> px = f.camera.Project(p_C);
    if (!px || !f.camera.Contains(*px)) continue;
    const int r = static_cast<int>(std::ceil(0.5 * voxel_m * f.camera.fx() / p_C.z()));
    const int cu = static_cast<int>(std::lround(px->x())),
              cv = static_cast<int>(std::lround(px->y()));
    for (int v = std::max(0, cv - r); v <= std::min(f.depth.rows - 1, cv + r); ++v) {
      for (int u = std::max(0, cu - r); u <= std::min(f.depth.cols - 1, cu + r); ++u) {
        float& z = zbuffer.at<float>(v, u);
        if (z == 0 || p_C.z() < z) z = static_cast<float>(p_C.z());
      }
    }
  }
  std::vector<double> dz;
  for (int v = 0; v < f.depth.rows; ++v) {
    for (int u = 0; u < f.depth.cols; ++u) {
      const float a = zbuffer.at<float>(v, u), b = f.depth.at<float>(v, u);
      if (a > 0 && b > 0) dz.push_back(std::abs(a - b));
    }
  }
  EXPECT_GT(dz.size(), 2000u);
  std::nth_element(dz.begin(), dz.begin() + dz.size() / 2, dz.end());
  return dz[dz.size() / 2];
}

void FuseAndCheck(const Dataset& dataset, const std::vector<size_t>& indices, float voxel_m,
                  float truncation_m, float max_depth_m) {
  const PosedFrame first = *dataset.Load(indices.front());
  const tsdf::VolumeSpec spec = SpecAround(first, voxel_m, truncation_m, max_depth_m);
  std::unique_ptr<tsdf::TsdfFusion> fusion = tsdf::MakeCpuTsdfFusion(spec);
  std::vector<PosedFrame> frames;
  for (size_t i : indices) {
    frames.push_back(*dataset.Load(i));
    ASSERT_GE(fusion->IntegrateGeometry(AsFusionFrame(frames.back())), 0);
  }
  tsdf::VolumeData volume;
  ASSERT_TRUE(fusion->Download(&volume));
  const PointCloud cloud = ExtractSurface(volume);
  ASSERT_GT(cloud.size(), 10000u);
  ASSERT_EQ(cloud.normals.size(), cloud.size());
  ASSERT_EQ(cloud.channels.at("relevancy_0").size(), cloud.size());
  for (size_t k : {size_t{0}, frames.size() / 2, frames.size() - 1}) {
    const double median = MedianDepthAgreement(cloud, frames[k], voxel_m);
    std::printf("%s: %zu points, median |dz| against %s %.2f mm (voxel %.1f mm)\n",
                dataset.dir().filename().c_str(), cloud.size(), frames[k].id.c_str(), median * 1e3,
                voxel_m * 1e3);
    EXPECT_LT(median, 2 * voxel_m) << frames[k].id;
  }
}

TEST(SurfaceExtractionTest, ApcTabletopAgreesWithItsDepth) {
  P2A_REQUIRE_DATA(dir, "apc_tabletop_tsdf_fusion/sample");
  absl::StatusOr<Dataset> dataset = Dataset::Open(dir);
  ASSERT_TRUE(dataset.ok());
  std::vector<size_t> all(dataset->size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = i;
  FuseAndCheck(*dataset, all, 0.004f, 0.016f, 1.2f);
}

TEST(SurfaceExtractionTest, SevenScenesAgreesWithItsDepth) {
  P2A_REQUIRE_DATA(dir, "sevenscenes_tsdf_fusion/data");
  absl::StatusOr<Dataset> dataset = Dataset::Open(dir);
  ASSERT_TRUE(dataset.ok());
  std::vector<size_t> frames;
  for (size_t i = 0; i < dataset->size(); ++i) {
    const int number = std::atoi(dataset->frames()[i].id.c_str() + 6);
    if (number >= 150 && number <= 199) frames.push_back(i);
  }
  ASSERT_EQ(frames.size(), 50u);
  FuseAndCheck(*dataset, frames, 0.01f, 0.04f, 3.0f);
}

TEST(SurfaceExtractionTest, CropKeepsOnlyTheBox) {
  tsdf::VolumeSpec spec;
  spec.blocks[0] = spec.blocks[1] = spec.blocks[2] = 16 / tsdf::kBlockSide;
  spec.voxel_size_m = 0.01f;
  tsdf::VolumeData volume(spec);
  // A plane z = 0.075 as a signed distance, observed everywhere.
  for (int z = 0; z < 16; ++z) {
    for (int y = 0; y < 16; ++y) {
      for (int x = 0; x < 16; ++x) {
        const int64_t i = tsdf::VoxelIndex(spec, x, y, z);
        volume.tsdf[i] = std::clamp((0.075f - (z + 0.5f) * 0.01f) / 0.02f, -1.f, 1.f);
        volume.weight[i] = 1;
      }
    }
  }
  PointCloud all = ExtractSurface(volume);
  EXPECT_EQ(all.size(), 256u);
  for (size_t i = 0; i < all.size(); ++i) {
    EXPECT_NEAR(all.points[i].z(), 0.075f, 1e-5f);
    EXPECT_NEAR(all.normals[i].z(), -1.f, 1e-5f);  // tsdf grows downwards here: "outside" is below
  }
  SurfaceExtractionOptions options;
  options.crop_min_W = Eigen::Vector3f(0, 0, 0);
  options.crop_max_W = Eigen::Vector3f(0.08f, 0.16f, 0.16f);
  EXPECT_EQ(ExtractSurface(volume, options).size(), 8u * 16u);
}

}  // namespace
}  // namespace p2a
