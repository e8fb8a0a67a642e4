// Small math shared verbatim by CPU and CUDA code: one definition of every per-element numeric.
// Needs only the standard library, so kernels can be built where no -dev library exists.
#pragma once

#include <cmath>

#if defined(__CUDACC__)
#define P2A_HD __host__ __device__ __forceinline__
#else
#define P2A_HD inline
#endif

namespace p2a::kernels {

struct Vec3f {
  float x = 0.f, y = 0.f, z = 0.f;
};

P2A_HD Vec3f operator+(Vec3f a, Vec3f b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
P2A_HD Vec3f operator-(Vec3f a, Vec3f b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
P2A_HD Vec3f operator*(float s, Vec3f a) { return {s * a.x, s * a.y, s * a.z}; }
P2A_HD float Dot(Vec3f a, Vec3f b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
P2A_HD float Norm(Vec3f a) { return sqrtf(Dot(a, a)); }

// A rigid transform X_AB as a row-major rotation and a translation: p_A = R * p_B + t.
struct Pose34f {
  float r[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  float t[3] = {0, 0, 0};
};

P2A_HD Vec3f Apply(const Pose34f& X_AB, Vec3f p_B) {
  return {X_AB.r[0] * p_B.x + X_AB.r[1] * p_B.y + X_AB.r[2] * p_B.z + X_AB.t[0],
          X_AB.r[3] * p_B.x + X_AB.r[4] * p_B.y + X_AB.r[5] * p_B.z + X_AB.t[1],
          X_AB.r[6] * p_B.x + X_AB.r[7] * p_B.y + X_AB.r[8] * p_B.z + X_AB.t[2]};
}

P2A_HD Pose34f Inverse(const Pose34f& X_AB) {
  Pose34f X_BA;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X_BA.r[3 * r + c] = X_AB.r[3 * c + r];
  }
  for (int r = 0; r < 3; ++r) {
    X_BA.t[r] = -(X_BA.r[3 * r] * X_AB.t[0] + X_BA.r[3 * r + 1] * X_AB.t[1] +
                  X_BA.r[3 * r + 2] * X_AB.t[2]);
  }
  return X_BA;
}

}  // namespace p2a::kernels
