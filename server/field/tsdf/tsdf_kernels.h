// Per-voxel numerics of TSDF fusion with colour and relevancy channels, shared verbatim by the
// CPU and CUDA backends. The volume is a dense grid of 4^3-voxel blocks stored block-major, so that
// a frame touches only the blocks its truncation band crosses and each block is one CUDA block.
#pragma once

#include <cstdint>

#include "common/kernels/camera_model.h"

namespace p2a::tsdf {

using kernels::CameraIntrinsics;
using kernels::Inverse;

// fminf without NaN handling: inlined on the CPU at -O2, where libm's fminf is a call.
P2A_HD float MinF(float a, float b) { return a < b ? a : b; }
using kernels::Pose34f;
using kernels::Vec3f;

inline constexpr int kBlockSide = 4;
inline constexpr int kBlockVoxels = kBlockSide * kBlockSide * kBlockSide;

struct VolumeSpec {
  Vec3f origin_W;  // min corner of the volume in the world frame
  float voxel_size_m = 0.002f;
  int blocks[3] = {0, 0, 0};  // blocks along x, y, z
  float truncation_m = 0.01f;
  float max_weight = 64.f;
  float min_depth_m = 0.1f;
  float max_depth_m = 3.f;
  int relevancy_channels = 1;

  P2A_HD int voxels(int axis) const { return blocks[axis] * kBlockSide; }
  P2A_HD int block_count() const { return blocks[0] * blocks[1] * blocks[2]; }
  P2A_HD int64_t voxel_count() const { return static_cast<int64_t>(block_count()) * kBlockVoxels; }
};

// Linear index of voxel (x, y, z) in the block-major layout.
P2A_HD int64_t VoxelIndex(const VolumeSpec& s, int x, int y, int z) {
  const int b = (z / kBlockSide * s.blocks[1] + y / kBlockSide) * s.blocks[0] + x / kBlockSide;
  const int l = ((z % kBlockSide) * kBlockSide + y % kBlockSide) * kBlockSide + x % kBlockSide;
  return static_cast<int64_t>(b) * kBlockVoxels + l;
}

// Voxel coordinates of local voxel `l` of block `b`.
P2A_HD void VoxelCoords(const VolumeSpec& s, int b, int l, int* x, int* y, int* z) {
  *x = (b % s.blocks[0]) * kBlockSide + l % kBlockSide;
  *y = (b / s.blocks[0] % s.blocks[1]) * kBlockSide + l / kBlockSide % kBlockSide;
  *z = (b / (s.blocks[0] * s.blocks[1])) * kBlockSide + l / (kBlockSide * kBlockSide);
}

P2A_HD Vec3f VoxelCentre(const VolumeSpec& s, int x, int y, int z) {
  return {s.origin_W.x + (x + 0.5f) * s.voxel_size_m, s.origin_W.y + (y + 0.5f) * s.voxel_size_m,
          s.origin_W.z + (z + 0.5f) * s.voxel_size_m};
}

// A block's voxel centres in camera coordinates: its first voxel's centre and the steps along the
// volume's axes. A voxel then costs three multiply-adds instead of a full rigid transform.
struct BlockInCamera {
  Vec3f origin_C, step_x, step_y, step_z;
};

P2A_HD BlockInCamera BlockToCamera(const VolumeSpec& s, const Pose34f& X_CW, int b) {
  int x, y, z;
  VoxelCoords(s, b, 0, &x, &y, &z);
  const float h = s.voxel_size_m;
  return {Apply(X_CW, VoxelCentre(s, x, y, z)),
          {X_CW.r[0] * h, X_CW.r[3] * h, X_CW.r[6] * h},
          {X_CW.r[1] * h, X_CW.r[4] * h, X_CW.r[7] * h},
          {X_CW.r[2] * h, X_CW.r[5] * h, X_CW.r[8] * h}};
}

// Local voxel (lx, ly, lz) of the block in camera coordinates, summed in one fixed order so that
// the CPU (which hoists the row terms) and CUDA (a voxel per thread) agree to the bit.
P2A_HD Vec3f VoxelInCamera(const BlockInCamera& c, int lx, int ly, int lz) {
  const float fx = static_cast<float>(lx), fy = static_cast<float>(ly), fz = static_cast<float>(lz);
  return {c.origin_C.x + fz * c.step_z.x + fy * c.step_y.x + fx * c.step_x.x,
          c.origin_C.y + fz * c.step_z.y + fy * c.step_y.y + fx * c.step_x.y,
          c.origin_C.z + fz * c.step_z.z + fy * c.step_y.z + fx * c.step_x.z};
}

// floorf without a libm call (baseline x86-64 has no rounding instruction).
P2A_HD int FloorToInt(float x) {
  const int i = static_cast<int>(x);
  return x < i ? i - 1 : i;
}

// Block containing world point p, or -1 outside the volume.
P2A_HD int BlockOf(const VolumeSpec& s, Vec3f p_W) {
  const float inv_side = 1.f / (s.voxel_size_m * kBlockSide);
  const int bx = FloorToInt((p_W.x - s.origin_W.x) * inv_side);
  const int by = FloorToInt((p_W.y - s.origin_W.y) * inv_side);
  const int bz = FloorToInt((p_W.z - s.origin_W.z) * inv_side);
  if (bx < 0 || by < 0 || bz < 0 || bx >= s.blocks[0] || by >= s.blocks[1] || bz >= s.blocks[2]) {
    return -1;
  }
  return (bz * s.blocks[1] + by) * s.blocks[0] + bx;
}

// One view as the kernels see it: depth in metres (0 = none), colour BGR, the camera and X_CW.
struct FrameView {
  const float* depth_m = nullptr;
  const uint8_t* color_bgr = nullptr;  // may be null: geometry without colour
  CameraIntrinsics camera;
  Pose34f X_CW;
};

// Pixels between the samples that find a frame's active blocks: as many as keep the samples
// within half a block of each other at the volume's far corner (2 for a wrist camera at 2 mm).
inline int MarkStride(const VolumeSpec& s, const FrameView& f) {
  float far_z = 0.f;
  for (int corner = 0; corner < 8; ++corner) {
    const Vec3f p_W{s.origin_W.x + (corner & 1 ? s.voxels(0) * s.voxel_size_m : 0.f),
                    s.origin_W.y + (corner & 2 ? s.voxels(1) * s.voxel_size_m : 0.f),
                    s.origin_W.z + (corner & 4 ? s.voxels(2) * s.voxel_size_m : 0.f)};
    far_z = fmaxf(far_z, Apply(f.X_CW, p_W).z);
  }
  const float footprint_m = far_z / fmaxf(f.camera.fx, f.camera.fy);
  const int stride = static_cast<int>(0.5f * kBlockSide * s.voxel_size_m / footprint_m);
  return stride < 1 ? 1 : (stride > 4 ? 4 : stride);
}

// Calls mark(block) for the blocks that the truncation band of pixel (u, v) crosses.
template <typename MarkFn>
P2A_HD void MarkBandBlocks(const VolumeSpec& s, const FrameView& f, const Pose34f& X_WC, int u,
                           int v, MarkFn mark) {
  const float d = f.depth_m[v * f.camera.width + u];
  if (!(d >= s.min_depth_m && d <= s.max_depth_m)) return;
  // Five samples across the band (2 * truncation is shorter than a block side), along the pixel's
  // ray in the world: one unprojection and rotation per pixel, not per sample.
  const Vec3f ray_C = UnprojectPixel(f.camera, static_cast<float>(u), static_cast<float>(v), 1.f);
  const Vec3f ray_W{X_WC.r[0] * ray_C.x + X_WC.r[1] * ray_C.y + X_WC.r[2] * ray_C.z,
                    X_WC.r[3] * ray_C.x + X_WC.r[4] * ray_C.y + X_WC.r[5] * ray_C.z,
                    X_WC.r[6] * ray_C.x + X_WC.r[7] * ray_C.y + X_WC.r[8] * ray_C.z};
  for (int i = -2; i <= 2; ++i) {
    const float z = d + 0.5f * i * s.truncation_m;
    const int b =
        BlockOf(s, {X_WC.t[0] + z * ray_W.x, X_WC.t[1] + z * ray_W.y, X_WC.t[2] + z * ray_W.z});
    if (b >= 0) mark(b);
  }
}

// Signed distance along the view ray from the voxel at p_C to the measured surface, or a value
// below -truncation when the voxel is hidden, outside the image or without depth. Sets the pixel.
P2A_HD float ProjectiveSdf(const VolumeSpec& s, const FrameView& f, Vec3f p_C, int* pixel) {
  float u, v;
  if (!kernels::ProjectPoint(f.camera, p_C, &u, &v)) return -1e30f;
  const int ui = static_cast<int>(u + 0.5f), vi = static_cast<int>(v + 0.5f);
  if (u < -0.5f || v < -0.5f || ui >= f.camera.width || vi >= f.camera.height) return -1e30f;
  *pixel = vi * f.camera.width + ui;
  const float d = f.depth_m[*pixel];
  if (!(d >= s.min_depth_m && d <= s.max_depth_m)) return -1e30f;
  return d - p_C.z;
}

// The geometry and colour update of one voxel by one frame: weighted running averages.
P2A_HD void IntegrateGeometryVoxel(const VolumeSpec& s, const FrameView& f, int64_t index,
                                   Vec3f p_C, float* tsdf, float* weight, uint8_t* color_bgra) {
  int pixel = 0;
  const float sdf = ProjectiveSdf(s, f, p_C, &pixel);
  if (sdf < -s.truncation_m) return;
  const float observed = MinF(1.f, sdf / s.truncation_m);
  const float w = weight[index];
  tsdf[index] = (tsdf[index] * w + observed) / (w + 1.f);
  weight[index] = MinF(w + 1.f, s.max_weight);
  if (f.color_bgr != nullptr && sdf < s.truncation_m) {
    uint8_t* c = color_bgra + 4 * index;
    const float cw = c[3];  // colour has its own count: only near-surface views paint it
    const float inv = 1.f / (cw + 1.f);
    for (int k = 0; k < 3; ++k) {
      c[k] = static_cast<uint8_t>((c[k] * cw + f.color_bgr[3 * pixel + k]) * inv + 0.5f);
    }
    c[3] = static_cast<uint8_t>(MinF(cw + 1.f, 255.f));
  }
}

// The relevancy update of one voxel by one view's mask (255 = 1), near the surface only.
P2A_HD void IntegrateRelevancyVoxel(const VolumeSpec& s, const FrameView& f, const uint8_t* mask,
                                    int64_t index, Vec3f p_C, float* relevancy,
                                    float* relevancy_weight) {
  int pixel = 0;
  const float sdf = ProjectiveSdf(s, f, p_C, &pixel);
  if (sdf < -s.truncation_m || sdf > s.truncation_m) return;
  const float w = relevancy_weight[index];
  relevancy[index] = (relevancy[index] * w + mask[pixel] * (1.f / 255.f)) / (w + 1.f);
  relevancy_weight[index] = MinF(w + 1.f, s.max_weight);
}

}  // namespace p2a::tsdf
