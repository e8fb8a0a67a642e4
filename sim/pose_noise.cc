#include "sim/pose_noise.h"

#include <Eigen/Geometry>
#include <cmath>

#include "absl/strings/str_format.h"
#include "sim/random.h"

namespace p2a::sim {
namespace {

using Eigen::Vector3d;

// Salts, so that the hand-eye error and the jitter of reading 0 are independent draws.
constexpr uint64_t kHandEyeSalt = 0x68616e645f657965ULL;
constexpr uint64_t kJitterSalt = 0x6a69747465727321ULL;

double Radians(double degrees) { return degrees * M_PI / 180.0; }

// A direction uniform on the unit sphere (normalised Gaussian vector).
Vector3d RandomDirection(Rng& rng) {
  while (true) {
    const Vector3d d(rng.Normal(), rng.Normal(), rng.Normal());
    if (d.norm() > 1e-9) return d.normalized();
  }
}

Eigen::Matrix3d RotationFromVector(const Vector3d& rotation_vector) {
  const double angle = rotation_vector.norm();
  if (angle == 0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rotation_vector / angle).toRotationMatrix();
}

}  // namespace

std::string PoseNoiseOptions::Describe() const {
  if (!enabled) return "exact poses";
  return absl::StrFormat(
      "hand-eye error %.1f mm / %.2f deg per scan, jitter %.2f mm / %.2f deg per view (seed %d)",
      1e3 * hand_eye_translation_m, hand_eye_rotation_deg, 1e3 * jitter_translation_m,
      jitter_rotation_deg, seed);
}

RigidTransform HandEyeError(const PoseNoiseOptions& options) {
  if (!options.enabled) return RigidTransform();
  Rng rng(HashCombine(options.seed, kHandEyeSalt));
  const Vector3d axis = RandomDirection(rng);
  const Vector3d offset = RandomDirection(rng) * options.hand_eye_translation_m;
  return RigidTransform(
      Eigen::AngleAxisd(Radians(options.hand_eye_rotation_deg), axis).toRotationMatrix(), offset);
}

RigidTransform PoseJitter::Apply(const RigidTransform& X_WA) const {
  return RigidTransform(R_W * X_WA.rotation(), X_WA.translation() + offset_W);
}

PoseJitter ReadingJitter(const PoseNoiseOptions& options, uint64_t reading) {
  PoseJitter jitter;
  if (!options.enabled) return jitter;
  Rng rng(HashCombine(HashCombine(options.seed, kJitterSalt), reading));
  const double sigma_r = Radians(options.jitter_rotation_deg);
  jitter.R_W = RotationFromVector(Vector3d(rng.Normal(), rng.Normal(), rng.Normal()) * sigma_r);
  jitter.offset_W =
      Vector3d(rng.Normal(), rng.Normal(), rng.Normal()) * options.jitter_translation_m;
  return jitter;
}

CameraPose ReportedCameraPose(const CameraPose& true_pose, int view,
                              const PoseNoiseOptions& options) {
  if (!options.enabled) return true_pose;
  const RigidTransform X_WC_believed = true_pose.X_WC() * HandEyeError(options).inverse();
  return CameraPose::FromWorldFromCamera(
      ReadingJitter(options, static_cast<uint64_t>(view)).Apply(X_WC_believed));
}

}  // namespace p2a::sim
