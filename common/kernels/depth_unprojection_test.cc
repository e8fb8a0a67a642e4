#include "common/kernels/depth_unprojection.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

namespace p2a::kernels {
namespace {

CameraIntrinsics TestCamera() {
  CameraIntrinsics k;
  k.width = 64;
  k.height = 48;
  k.fx = 60.f;
  k.fy = 62.f;
  k.cx = 31.2f;
  k.cy = 23.7f;
  return k;
}

// A camera rotated 90 degrees about z and moved, so a swapped convention would show.
Pose34f TestPose() {
  Pose34f X_WC;
  const float r[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  for (int i = 0; i < 9; ++i) X_WC.r[i] = r[i];
  X_WC.t[0] = 0.3f;
  X_WC.t[1] = -0.2f;
  X_WC.t[2] = 1.0f;
  return X_WC;
}

// Depth of a slanted plane z = 1 + 0.004 u, in millimetres, with both invalid sentinels.
std::vector<uint16_t> PlaneDepth(const CameraIntrinsics& k) {
  std::vector<uint16_t> depth(k.width * k.height);
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) depth[v * k.width + u] = 1000 + 4 * u;
  }
  depth[5] = 0;
  depth[7] = 0xFFFF;
  return depth;
}

TEST(CameraModelTest, UndistortInvertsDistort) {
  CameraIntrinsics k = TestCamera();
  k.k1 = -0.12f;
  k.k2 = 0.03f;
  k.p1 = 0.001f;
  k.p2 = -0.002f;
  for (float x = -0.5f; x <= 0.5f; x += 0.1f) {
    for (float y = -0.4f; y <= 0.4f; y += 0.1f) {
      float xd, yd, xu, yu;
      Distort(k, x, y, &xd, &yd);
      Undistort(k, xd, yd, &xu, &yu);
      EXPECT_NEAR(xu, x, 1e-5f);
      EXPECT_NEAR(yu, y, 1e-5f);
    }
  }
}

TEST(CameraModelTest, ProjectInvertsUnproject) {
  CameraIntrinsics k = TestCamera();
  k.k1 = 0.05f;
  float u, v;
  const Vec3f p = UnprojectPixel(k, 10.f, 40.f, 2.5f);
  EXPECT_FLOAT_EQ(p.z, 2.5f);
  ASSERT_TRUE(ProjectPoint(k, p, &u, &v));
  EXPECT_NEAR(u, 10.f, 1e-3f);
  EXPECT_NEAR(v, 40.f, 1e-3f);
  EXPECT_FALSE(ProjectPoint(k, Vec3f{0.f, 0.f, -1.f}, &u, &v));
}

TEST(DepthUnprojectionTest, CpuPointsMatchAnalyticGeometry) {
  const CameraIntrinsics k = TestCamera();
  const Pose34f X_WC = TestPose();
  const std::vector<uint16_t> depth = PlaneDepth(k);
  std::vector<Vec3f> points;
  ASSERT_TRUE(MakeCpuDepthUnprojector()->Unproject({depth.data(), k.width, k.height, 1e-3f}, k,
                                                   X_WC, {}, &points));
  ASSERT_EQ(points.size(), depth.size());
  EXPECT_TRUE(std::isnan(points[5].x));
  EXPECT_TRUE(std::isnan(points[7].x));
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const int i = v * k.width + u;
      if (i == 5 || i == 7) continue;
      const float z = 1.f + 0.004f * u;
      // Camera frame point, then X_WC by hand: x_W = -y_C + 0.3, y_W = x_C - 0.2, z_W = z_C + 1.
      const float x_C = (u - k.cx) / k.fx * z, y_C = (v - k.cy) / k.fy * z;
      EXPECT_NEAR(points[i].x, -y_C + 0.3f, 1e-5f);
      EXPECT_NEAR(points[i].y, x_C - 0.2f, 1e-5f);
      EXPECT_NEAR(points[i].z, z + 1.f, 1e-5f);
    }
  }
}

TEST(DepthUnprojectionTest, StrideAndRangeSelectPixels) {
  const CameraIntrinsics k = TestCamera();
  const std::vector<uint16_t> depth = PlaneDepth(k);
  UnprojectOptions options;
  options.stride = 5;
  options.max_depth_m = 1.1f;  // u <= 25 only
  std::vector<Vec3f> points;
  ASSERT_TRUE(MakeCpuDepthUnprojector()->Unproject({depth.data(), k.width, k.height, 1e-3f}, k,
                                                   Pose34f{}, options, &points));
  const int out_w = SampledCount(k.width, 5);
  ASSERT_EQ(out_w, 13);
  ASSERT_EQ(points.size(), static_cast<size_t>(out_w * SampledCount(k.height, 5)));
  for (int ox = 0; ox < out_w; ++ox) {
    EXPECT_EQ(std::isnan(points[out_w + ox].z), ox * 5 > 25) << "column " << ox;
  }
}

TEST(DepthUnprojectionTest, CudaMatchesCpu) {
  auto cuda = MakeCudaDepthUnprojector();
  if (!cuda) GTEST_SKIP() << "no CUDA device (or a CPU-only build): CUDA path not tested here";
  CameraIntrinsics k = TestCamera();
  k.k1 = -0.1f;
  k.p2 = 0.002f;
  const std::vector<uint16_t> depth = PlaneDepth(k);
  for (int stride : {1, 3}) {
    UnprojectOptions options;
    options.stride = stride;
    std::vector<Vec3f> cpu_points, cuda_points;
    const DepthImageU16 image{depth.data(), k.width, k.height, 1e-3f};
    ASSERT_TRUE(MakeCpuDepthUnprojector()->Unproject(image, k, TestPose(), options, &cpu_points));
    ASSERT_TRUE(cuda->Unproject(image, k, TestPose(), options, &cuda_points));
    ASSERT_EQ(cpu_points.size(), cuda_points.size());
    for (size_t i = 0; i < cpu_points.size(); ++i) {
      ASSERT_EQ(std::isnan(cpu_points[i].x), std::isnan(cuda_points[i].x)) << i;
      if (std::isnan(cpu_points[i].x)) continue;
      // Fused multiply-adds on the GPU differ from the CPU in the last bits only.
      EXPECT_NEAR(cpu_points[i].x, cuda_points[i].x, 1e-5f) << i;
      EXPECT_NEAR(cpu_points[i].y, cuda_points[i].y, 1e-5f) << i;
      EXPECT_NEAR(cpu_points[i].z, cuda_points[i].z, 1e-5f) << i;
    }
  }
}

}  // namespace
}  // namespace p2a::kernels
