#include "sim/pose_noise.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <vector>

namespace p2a::sim {
namespace {

using Eigen::Vector3d;

constexpr double kDeg = M_PI / 180.0;

CameraPose SomeCamera(int i) {
  return LookAt(Vector3d(0.3 + 0.02 * i, -0.2 + 0.03 * i, 0.5), Vector3d(0.55, 0, 0.05));
}

PoseNoiseOptions HandEyeOnly(uint64_t seed) {
  PoseNoiseOptions options;
  options.enabled = true;
  options.jitter_translation_m = 0;
  options.jitter_rotation_deg = 0;
  options.seed = seed;
  return options;
}

// The rotation vector (axis times angle, radians) of R.
Vector3d RotationVector(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

TEST(PoseNoiseTest, HandEyeErrorHasTheRequestedMagnitudeInASeededDirection) {
  std::vector<Vector3d> offsets;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    const RigidTransform E = HandEyeError(HandEyeOnly(seed));
    EXPECT_NEAR(E.translation().norm(), 0.002, 1e-12);
    EXPECT_NEAR(E.AngleTo(RigidTransform()), 0.3 * kDeg, 1e-7);
    EXPECT_TRUE(E.IsApprox(HandEyeError(HandEyeOnly(seed))));  // drawn from the seed alone
    offsets.push_back(E.translation());
  }
  // Random directions: not all alike, and no axis preferred on average.
  Vector3d mean = Vector3d::Zero();
  for (const Vector3d& t : offsets) mean += t / offsets.size();
  EXPECT_LT(mean.norm(), 0.001);
  EXPECT_GT((offsets[0] - offsets[1]).norm(), 1e-4);

  PoseNoiseOptions larger = HandEyeOnly(3);
  larger.hand_eye_translation_m = 0.01;
  larger.hand_eye_rotation_deg = 1.0;
  EXPECT_NEAR(HandEyeError(larger).translation().norm(), 0.01, 1e-12);
  EXPECT_NEAR(HandEyeError(larger).AngleTo(RigidTransform()), 1.0 * kDeg, 1e-7);
}

TEST(PoseNoiseTest, HandEyeErrorIsTheSameForEveryViewOfAScan) {
  const PoseNoiseOptions options = HandEyeOnly(7);
  const RigidTransform E = HandEyeError(options);
  for (int view = 0; view < 12; ++view) {
    const CameraPose truth = SomeCamera(view);
    const CameraPose reported = ReportedCameraPose(truth, view, options);
    // On the camera side: X_WC_reported = X_WC_true * E^-1 in every view.
    const RigidTransform X_CtrueCrep = truth.X_CW() * reported.X_WC();
    EXPECT_TRUE(X_CtrueCrep.IsApprox(E.inverse(), 1e-9)) << "view " << view;
    EXPECT_NEAR((reported.position_W() - truth.position_W()).norm(), 0.002, 1e-9);
    EXPECT_NEAR(reported.X_WC().AngleTo(truth.X_WC()), 0.3 * kDeg, 1e-7);
  }
  // Another scan (seed) has another error.
  EXPECT_FALSE(HandEyeError(HandEyeOnly(8)).IsApprox(E, 1e-6));
}

TEST(PoseNoiseTest, JitterDiffersPerViewWithTheRequestedSpread) {
  PoseNoiseOptions options;
  options.enabled = true;
  options.hand_eye_translation_m = 0;
  options.hand_eye_rotation_deg = 0;
  options.seed = 11;
  constexpr int kViews = 4000;
  Vector3d sum_t = Vector3d::Zero(), sum_t2 = Vector3d::Zero();
  Vector3d sum_r = Vector3d::Zero(), sum_r2 = Vector3d::Zero();
  RigidTransform previous;
  int repeated = 0;
  for (int view = 0; view < kViews; ++view) {
    const CameraPose truth = SomeCamera(view % 7);
    const CameraPose reported = ReportedCameraPose(truth, view, options);
    const Vector3d t = reported.position_W() - truth.position_W();
    const Vector3d r =
        RotationVector(reported.X_WC().rotation() * truth.X_WC().rotation().transpose());
    sum_t += t;
    sum_t2 += t.cwiseProduct(t);
    sum_r += r;
    sum_r2 += r.cwiseProduct(r);
    const RigidTransform error = truth.X_CW() * reported.X_WC();
    if (view > 0 && error.IsApprox(previous, 1e-12)) ++repeated;
    previous = error;
  }
  EXPECT_EQ(repeated, 0);  // every view its own draw
  for (int axis = 0; axis < 3; ++axis) {
    const double mean_t = sum_t[axis] / kViews, mean_r = sum_r[axis] / kViews;
    const double std_t = std::sqrt(sum_t2[axis] / kViews - mean_t * mean_t);
    const double std_r = std::sqrt(sum_r2[axis] / kViews - mean_r * mean_r);
    // A standard deviation from 4000 draws is within 5% of the true one (about 4 sigma).
    EXPECT_NEAR(std_t, 0.0005, 0.05 * 0.0005) << "axis " << axis;
    EXPECT_NEAR(std_r, 0.1 * kDeg, 0.05 * 0.1 * kDeg) << "axis " << axis;
    EXPECT_NEAR(mean_t, 0, 4 * 0.0005 / std::sqrt(kViews)) << "axis " << axis;
    EXPECT_NEAR(mean_r, 0, 4 * 0.1 * kDeg / std::sqrt(kViews)) << "axis " << axis;
  }
  // The same view of the same scan reads the same; the jitter is seeded.
  EXPECT_TRUE(ReportedCameraPose(SomeCamera(1), 5, options)
                  .X_WC()
                  .IsApprox(ReportedCameraPose(SomeCamera(1), 5, options).X_WC()));
}

TEST(PoseNoiseTest, ReadingJitterMovesAFrameAboutItsOwnOrigin) {
  PoseNoiseOptions options;
  options.enabled = true;
  options.jitter_translation_m = 0;  // rotation only: the origin must stay put
  const RigidTransform X_WA(Eigen::Matrix3d::Identity(), Vector3d(0.5, 0.2, 0.4));
  const RigidTransform read = ReadingJitter(options, 3).Apply(X_WA);
  EXPECT_LT((read.translation() - X_WA.translation()).norm(), 1e-12);
  EXPECT_GT(read.AngleTo(X_WA), 1e-5);
}

TEST(PoseNoiseTest, DisabledGivesExactPoses) {
  PoseNoiseOptions options;  // enabled = false, magnitudes at their defaults
  options.seed = 99;
  EXPECT_TRUE(HandEyeError(options).IsApprox(RigidTransform(), 0));
  for (int view = 0; view < 5; ++view) {
    const CameraPose truth = SomeCamera(view);
    EXPECT_TRUE(ReportedCameraPose(truth, view, options).X_WC().IsApprox(truth.X_WC(), 0));
    const PoseJitter jitter = ReadingJitter(options, view);
    EXPECT_TRUE(jitter.Apply(truth.X_WC()).IsApprox(truth.X_WC(), 0));
  }
  EXPECT_EQ(options.Describe(), "exact poses");
  options.enabled = true;
  EXPECT_NE(options.Describe().find("2.0 mm"), std::string::npos) << options.Describe();
}

}  // namespace
}  // namespace p2a::sim
