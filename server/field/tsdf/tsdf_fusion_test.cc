// TSDF fusion on an analytic scene (a sphere on a plane): the fused surface lies where the geometry
// is, relevancy follows the masks, and the CUDA backend reproduces the CPU one voxel for voxel.
#include "server/field/tsdf/tsdf_fusion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace p2a::tsdf {
namespace {

constexpr float kRadius = 0.06f;
const Vec3f kCentre{0.02f, -0.01f, kRadius};  // resting on the plane z = 0

Vec3f Normalized(Vec3f a) { return (1.f / kernels::Norm(a)) * a; }
Vec3f Cross(Vec3f a, Vec3f b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

// X_WC of a camera at eye looking at the origin, OpenCV axes, world z up.
Pose34f LookAtOrigin(Vec3f eye) {
  const Vec3f z = Normalized(-1.f * eye);
  const Vec3f y = Normalized(-1.f * (Vec3f{0, 0, 1} - kernels::Dot(Vec3f{0, 0, 1}, z) * z));
  const Vec3f x = Cross(y, z);
  Pose34f X_WC;
  const Vec3f cols[3] = {x, y, z};
  for (int c = 0; c < 3; ++c) {
    X_WC.r[c] = cols[c].x;
    X_WC.r[3 + c] = cols[c].y;
    X_WC.r[6 + c] = cols[c].z;
  }
  X_WC.t[0] = eye.x;
  X_WC.t[1] = eye.y;
  X_WC.t[2] = eye.z;
  return X_WC;
}

struct SyntheticView {
  CameraIntrinsics camera;
  Pose34f X_WC;
  std::vector<float> depth;
  std::vector<uint8_t> color;
  std::vector<uint8_t> sphere_mask;  // 255 where the sphere is seen
};

// Ray-casts the sphere and the plane: depth is z in the camera frame.
SyntheticView Render(Vec3f eye) {
  SyntheticView view;
  view.camera.width = 160;
  view.camera.height = 90;
  view.camera.fx = view.camera.fy = 115.f;
  view.camera.cx = 79.5f;
  view.camera.cy = 44.5f;
  view.X_WC = LookAtOrigin(eye);
  const int n = view.camera.width * view.camera.height;
  view.depth.assign(n, 0.f);
  view.color.assign(3 * n, 0);
  view.sphere_mask.assign(n, 0);
  for (int v = 0; v < view.camera.height; ++v) {
    for (int u = 0; u < view.camera.width; ++u) {
      const Vec3f ray_C = kernels::UnprojectPixel(view.camera, u, v, 1.f);
      const Vec3f ray_W = Apply(view.X_WC, ray_C) - eye;  // not unit: t is camera z
      float t = 1e9f;
      bool sphere = false;
      const Vec3f oc = eye - kCentre;
      const float a = kernels::Dot(ray_W, ray_W), b = kernels::Dot(oc, ray_W);
      const float disc = b * b - a * (kernels::Dot(oc, oc) - kRadius * kRadius);
      if (disc >= 0) {
        const float ts = (-b - std::sqrt(disc)) / a;
        if (ts > 0) {
          t = ts;
          sphere = true;
        }
      }
      if (ray_W.z < 0) {
        const float tp = -eye.z / ray_W.z;
        if (tp < t) {
          t = tp;
          sphere = false;
        }
      }
      const int i = v * view.camera.width + u;
      if (t < 1e8f) view.depth[i] = t;
      view.sphere_mask[i] = sphere ? 255 : 0;
      view.color[3 * i + 2] = sphere ? 220 : 40;  // red sphere on a grey plane
      view.color[3 * i + 1] = 40 + (u % 7) * 10;
    }
  }
  return view;
}

std::vector<SyntheticView> Views() {
  std::vector<SyntheticView> views;
  for (int i = 0; i < 6; ++i) {
    const float a = i * 1.047f;
    views.push_back(Render({0.35f * std::cos(a), 0.35f * std::sin(a), 0.3f + 0.02f * i}));
  }
  return views;
}

VolumeSpec Spec() {
  VolumeSpec spec;
  spec.origin_W = {-0.128f, -0.128f, -0.032f};
  spec.voxel_size_m = 0.004f;
  spec.blocks[0] = spec.blocks[1] = 64 / kBlockSide;  // 0.256 m
  spec.blocks[2] = 40 / kBlockSide;                   // 0.16 m
  spec.truncation_m = 0.016f;
  spec.relevancy_channels = 2;
  return spec;
}

VolumeData Fuse(TsdfFusion* fusion, const std::vector<SyntheticView>& views) {
  for (const SyntheticView& v : views) {
    FusionFrame frame{v.depth.data(), v.color.data(), v.camera, Inverse(v.X_WC)};
    const int index = fusion->IntegrateGeometry(frame);
    EXPECT_EQ(index, fusion->frames() - 1);
    EXPECT_GT(fusion->active_blocks(index), 0);
    EXPECT_TRUE(fusion->IntegrateRelevancy(index, v.sphere_mask.data(), 1));
  }
  VolumeData data;
  EXPECT_TRUE(fusion->Download(&data));
  return data;
}

// Height of the tsdf zero crossing along the vertical line through voxel column (x, y).
float SurfaceHeight(const VolumeData& d, int x, int y) {
  for (int z = d.spec.voxels(2) - 1; z > 0; --z) {
    const int64_t hi = VoxelIndex(d.spec, x, y, z), lo = VoxelIndex(d.spec, x, y, z - 1);
    if (d.weight[hi] > 0 && d.weight[lo] > 0 && d.tsdf[hi] > 0 && d.tsdf[lo] <= 0) {
      const float f = d.tsdf[hi] / (d.tsdf[hi] - d.tsdf[lo]);
      return VoxelCentre(d.spec, x, y, z).z - f * d.spec.voxel_size_m;
    }
  }
  return NAN;
}

TEST(TsdfFusionTest, VoxelIndexRoundTrip) {
  const VolumeSpec s = Spec();
  for (int z : {0, 7, 8, 39}) {
    for (int y : {0, 5, 63}) {
      for (int x : {0, 9, 63}) {
        const int64_t i = VoxelIndex(s, x, y, z);
        int xx, yy, zz;
        VoxelCoords(s, static_cast<int>(i / kBlockVoxels), static_cast<int>(i % kBlockVoxels), &xx,
                    &yy, &zz);
        EXPECT_EQ(xx, x);
        EXPECT_EQ(yy, y);
        EXPECT_EQ(zz, z);
      }
    }
  }
}

TEST(TsdfFusionTest, CpuSurfaceLiesOnTheAnalyticGeometry) {
  const std::vector<SyntheticView> views = Views();
  const VolumeData d = Fuse(MakeCpuTsdfFusion(Spec()).get(), views);
  const VolumeSpec& s = d.spec;
  int checked = 0;
  for (int y = 4; y < s.voxels(1) - 4; y += 3) {
    for (int x = 4; x < s.voxels(0) - 4; x += 3) {
      const Vec3f c = VoxelCentre(s, x, y, 0);
      const float r2 =
          (c.x - kCentre.x) * (c.x - kCentre.x) + (c.y - kCentre.y) * (c.y - kCentre.y);
      // Sphere top where well inside its silhouette, the plane well outside it.
      float expected;
      if (r2 < 0.3f * kRadius * kRadius) {  // the flatter top: projective sdf is exact-ish
        expected = kCentre.z + std::sqrt(kRadius * kRadius - r2);
      } else if (r2 > 1.6f * kRadius * kRadius) {
        expected = 0.f;
      } else {
        continue;
      }
      const float h = SurfaceHeight(d, x, y);
      if (std::isnan(h)) continue;  // unobserved column at the edge of the views
      EXPECT_NEAR(h, expected, 0.5f * s.voxel_size_m) << "column " << x << "," << y;
      ++checked;
    }
  }
  EXPECT_GT(checked, 200);
}

TEST(TsdfFusionTest, RelevancyFollowsTheMasks) {
  const VolumeData d = Fuse(MakeCpuTsdfFusion(Spec()).get(), Views());
  const VolumeSpec& s = d.spec;
  double on_sphere = 0, on_plane = 0;
  int n_sphere = 0, n_plane = 0;
  for (int64_t i = 0; i < s.voxel_count(); ++i) {
    if (d.relevancy_weight[1][i] < 2) continue;
    int x, y, z;
    VoxelCoords(s, static_cast<int>(i / kBlockVoxels), static_cast<int>(i % kBlockVoxels), &x, &y,
                &z);
    const Vec3f p = VoxelCentre(s, x, y, z);
    const float to_sphere = kernels::Norm(p - kCentre) - kRadius;
    if (std::abs(to_sphere) < 0.004f && p.z > 0.03f) {
      on_sphere += d.relevancy[1][i];
      ++n_sphere;
    } else if (std::abs(p.z) < 0.004f && to_sphere > 0.03f) {
      on_plane += d.relevancy[1][i];
      ++n_plane;
    }
    EXPECT_EQ(d.relevancy_weight[0][i], 0.f);  // channel 0 was never given a mask
  }
  ASSERT_GT(n_sphere, 100);
  ASSERT_GT(n_plane, 100);
  EXPECT_GT(on_sphere / n_sphere, 0.9);
  EXPECT_LT(on_plane / n_plane, 0.05);
}

TEST(TsdfFusionTest, RejectsABadChannelOrFrame) {
  const SyntheticView v = Render({0.3f, 0.f, 0.3f});
  FusionFrame frame{v.depth.data(), v.color.data(), v.camera, Inverse(v.X_WC)};
  std::unique_ptr<TsdfFusion> fusion = MakeCpuTsdfFusion(Spec());
  const int index = fusion->IntegrateGeometry(frame);
  ASSERT_EQ(index, 0);
  EXPECT_FALSE(fusion->IntegrateRelevancy(index, v.sphere_mask.data(), 2));
  EXPECT_FALSE(fusion->IntegrateRelevancy(1, v.sphere_mask.data(), 0));
  EXPECT_TRUE(fusion->IntegrateRelevancy(index, v.sphere_mask.data(), 0));
}

// A prompt added after the scan: its masks, integrated into a channel made then, give what a
// channel present from the start gets, and the earlier channels keep their values.
void ExpectAddedChannelEqualsAFirstOne(std::unique_ptr<TsdfFusion> later,
                                       std::unique_ptr<TsdfFusion> from_start) {
  const std::vector<SyntheticView> views = Views();
  const VolumeData before = Fuse(later.get(), views);
  ASSERT_EQ(later->AddRelevancyChannel(), 2);
  EXPECT_EQ(later->spec().relevancy_channels, 3);
  for (int i = 0; i < later->frames(); ++i) {
    ASSERT_TRUE(later->IntegrateRelevancy(i, views[i].sphere_mask.data(), 2));
  }
  VolumeData after;
  ASSERT_TRUE(later->Download(&after));
  const VolumeData reference = Fuse(from_start.get(), views);
  ASSERT_EQ(after.relevancy.size(), 3u);
  EXPECT_EQ(after.relevancy[1], before.relevancy[1]);
  EXPECT_EQ(after.relevancy[2], reference.relevancy[1]);
  EXPECT_EQ(after.relevancy_weight[2], reference.relevancy_weight[1]);
  EXPECT_EQ(after.tsdf, before.tsdf);
}

TEST(TsdfFusionTest, CpuChannelAddedAfterTheScanEqualsOneFromTheStart) {
  ExpectAddedChannelEqualsAFirstOne(MakeCpuTsdfFusion(Spec()), MakeCpuTsdfFusion(Spec()));
}

TEST(TsdfFusionTest, CudaChannelAddedAfterTheScanEqualsOneFromTheStart) {
  std::unique_ptr<TsdfFusion> cuda = MakeCudaTsdfFusion(Spec());
  if (!cuda) GTEST_SKIP() << "no CUDA device (or a CPU-only build): CUDA fusion not tested here";
  ExpectAddedChannelEqualsAFirstOne(std::move(cuda), MakeCudaTsdfFusion(Spec()));
}

// What a field reports when CUDA fusion cannot start: which CUDA call failed, and why.
TEST(TsdfFusionTest, CudaFusionThatCannotStartSaysWhy) {
  std::string why;
  if (MakeCudaTsdfFusion(Spec(), &why) != nullptr) GTEST_SKIP() << "this machine has CUDA";
  EXPECT_FALSE(why.empty());
}

TEST(TsdfFusionTest, CudaMatchesCpu) {
  std::unique_ptr<TsdfFusion> cuda = MakeCudaTsdfFusion(Spec());
  if (!cuda) GTEST_SKIP() << "no CUDA device (or a CPU-only build): CUDA fusion not tested here";
  const std::vector<SyntheticView> views = Views();
  const VolumeData a = Fuse(MakeCpuTsdfFusion(Spec()).get(), views);
  const VolumeData b = Fuse(cuda.get(), views);
  // Same per-voxel code and no fused multiply-adds on the GPU: identical up to rounding.
  int64_t differing = 0;
  for (int64_t i = 0; i < a.spec.voxel_count(); ++i) {
    const bool same = std::abs(a.tsdf[i] - b.tsdf[i]) <= 1e-6f && a.weight[i] == b.weight[i] &&
                      std::abs(a.color_bgra[4 * i] - b.color_bgra[4 * i]) <= 1 &&
                      std::abs(a.relevancy[1][i] - b.relevancy[1][i]) <= 1e-6f &&
                      a.relevancy_weight[1][i] == b.relevancy_weight[1][i];
    differing += same ? 0 : 1;
  }
  EXPECT_EQ(differing, 0) << "of " << a.spec.voxel_count() << " voxels";
}

}  // namespace
}  // namespace p2a::tsdf
