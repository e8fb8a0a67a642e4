// The pinhole camera with Brown-Conrady distortion (OpenCV's k1 k2 p1 p2 k3), as plain data and
// host/device functions, so that CPU and CUDA code project and unproject with the same numerics.
// Pixel convention: OpenCV's, the centre of pixel (0, 0) is at (0, 0).
#pragma once

#include "common/kernels/hd.h"

namespace p2a::kernels {

struct CameraIntrinsics {
  int width = 0;
  int height = 0;
  float fx = 0.f, fy = 0.f, cx = 0.f, cy = 0.f;
  float k1 = 0.f, k2 = 0.f, p1 = 0.f, p2 = 0.f, k3 = 0.f;
};

P2A_HD bool HasDistortion(const CameraIntrinsics& k) {
  return k.k1 != 0.f || k.k2 != 0.f || k.p1 != 0.f || k.p2 != 0.f || k.k3 != 0.f;
}

// Normalised image coordinates (x/z, y/z) to distorted normalised coordinates.
P2A_HD void Distort(const CameraIntrinsics& k, float x, float y, float* xd, float* yd) {
  const float r2 = x * x + y * y;
  const float radial = 1.f + r2 * (k.k1 + r2 * (k.k2 + r2 * k.k3));
  *xd = x * radial + 2.f * k.p1 * x * y + k.p2 * (r2 + 2.f * x * x);
  *yd = y * radial + k.p1 * (r2 + 2.f * y * y) + 2.f * k.p2 * x * y;
}

// Inverse of Distort by fixed-point iteration; converges for the mild distortion of RGB-D cameras.
P2A_HD void Undistort(const CameraIntrinsics& k, float xd, float yd, float* x, float* y) {
  float xu = xd, yu = yd;
  for (int i = 0; i < 20; ++i) {
    float xe, ye;
    Distort(k, xu, yu, &xe, &ye);
    xu -= xe - xd;
    yu -= ye - yd;
  }
  *x = xu;
  *y = yu;
}

// Projects a point in camera coordinates; returns false behind the camera (z <= 0).
P2A_HD bool ProjectPoint(const CameraIntrinsics& k, Vec3f p_C, float* u, float* v) {
  if (!(p_C.z > 0.f)) return false;
  const float inv_z = 1.f / p_C.z;  // one division instead of two: this runs per voxel
  float x = p_C.x * inv_z, y = p_C.y * inv_z;
  if (HasDistortion(k)) Distort(k, x, y, &x, &y);
  *u = k.fx * x + k.cx;
  *v = k.fy * y + k.cy;
  return true;
}

// The point in camera coordinates at pixel (u, v) whose z equals depth (not its ray length).
P2A_HD Vec3f UnprojectPixel(const CameraIntrinsics& k, float u, float v, float depth) {
  float x = (u - k.cx) / k.fx, y = (v - k.cy) / k.fy;
  if (HasDistortion(k)) Undistort(k, x, y, &x, &y);
  return {x * depth, y * depth, depth};
}

}  // namespace p2a::kernels
