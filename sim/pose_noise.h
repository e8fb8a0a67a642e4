// Errors on the poses a robot reports for its wrist camera, as a lab has them: a hand-eye
// calibration that is off by a fixed rigid transform for a whole scan, and joint-reading jitter
// that differs from view to view. They change what the robot reports, never what the camera saw.
#pragma once

#include <cstdint>
#include <string>

#include "common/geometry/camera_pose.h"
#include "common/geometry/rigid_transform.h"

namespace p2a::sim {

struct PoseNoiseOptions {
  bool enabled = false;
  // A careful hand-eye calibration of a wrist camera is good to a few mm and a few tenths of a
  // degree (Tsai-Lenz / Park-Martin residuals on a Panda with a D435).
  double hand_eye_translation_m = 0.002;  // length of the offset, in a random direction
  double hand_eye_rotation_deg = 0.3;     // angle of the rotation, about a random axis
  // A Panda's pose repeatability is +-0.1 mm, but its joint readings put the flange a few
  // tenths of a mm and about a tenth of a degree off its true pose from one standstill to the
  // next (per-axis standard deviations).
  double jitter_translation_m = 0.0005;
  double jitter_rotation_deg = 0.1;
  uint64_t seed = 0;  // draws the hand-eye error; a scan's views, or an arm's readings, the jitter

  std::string Describe() const;
};

// The true hand-eye transform relative to the calibrated one: X_FC_true = X_FC_calibrated * E.
// Identity when noise is off; the same for every view of a scan (it depends on the seed only).
RigidTransform HandEyeError(const PoseNoiseOptions& options);

// The jitter of reading `reading` (a view of a scan, a call to an arm's pose): a rotation about
// the reported frame's origin in world axes, then a world-axis offset. Identity when off.
struct PoseJitter {
  Eigen::Matrix3d R_W = Eigen::Matrix3d::Identity();
  Eigen::Vector3d offset_W = Eigen::Vector3d::Zero();

  // X_WA as read with this jitter: rotated by R_W about its own origin, then moved by offset_W.
  RigidTransform Apply(const RigidTransform& X_WA) const;
};
PoseJitter ReadingJitter(const PoseNoiseOptions& options, uint64_t reading);

// The pose the robot reports for view `view` of a scan of a camera truly at true_pose:
// X_WC_reported = jitter_view(X_WC_true * E^-1), E = HandEyeError (the robot composes its joint
// reading with the calibrated hand-eye, so the calibration error sits on the camera side).
CameraPose ReportedCameraPose(const CameraPose& true_pose, int view,
                              const PoseNoiseOptions& options);

}  // namespace p2a::sim
