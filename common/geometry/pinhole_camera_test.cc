#include "common/geometry/pinhole_camera.h"

#include <gtest/gtest.h>

#include <cmath>

namespace p2a {
namespace {

PinholeCamera D435i() {
  absl::StatusOr<PinholeCamera> camera =
      PinholeCamera::Create(640, 360, 460.0, 460.0, 319.3, 181.2);
  EXPECT_TRUE(camera.ok());
  return *camera;
}

TEST(PinholeCameraTest, ProjectUnprojectRoundTrip) {
  const PinholeCamera camera = D435i();
  const Eigen::Vector3d p_C(0.12, -0.05, 0.8);
  const std::optional<Eigen::Vector2d> pixel = camera.Project(p_C);
  ASSERT_TRUE(pixel);
  EXPECT_NEAR(pixel->x(), 460.0 * 0.12 / 0.8 + 319.3, 1e-4);
  EXPECT_TRUE(camera.Unproject(*pixel, 0.8).isApprox(p_C, 1e-6));
  EXPECT_FALSE(camera.Project(Eigen::Vector3d(0, 0, -1)));
  EXPECT_NEAR(camera.Ray(*pixel).dot(p_C.normalized()), 1.0, 1e-9);
}

TEST(PinholeCameraTest, DistortionRoundTrip) {
  kernels::CameraIntrinsics k = D435i().intrinsics();
  k.k1 = -0.08f;
  k.k2 = 0.02f;
  k.p1 = 0.0005f;
  absl::StatusOr<PinholeCamera> camera = PinholeCamera::Create(k);
  ASSERT_TRUE(camera.ok());
  const Eigen::Vector3d p_C(0.25, 0.15, 0.7);
  const Eigen::Vector2d pixel = *camera->Project(p_C);
  EXPECT_GT((pixel - *D435i().Project(p_C)).norm(), 1.0);  // distortion moved it
  EXPECT_TRUE(camera->Unproject(pixel, 0.7).isApprox(p_C, 1e-5));
}

TEST(PinholeCameraTest, RescaleKeepsTheSameRays) {
  const PinholeCamera camera = D435i();
  absl::StatusOr<PinholeCamera> half = camera.Rescaled(320, 180);
  ASSERT_TRUE(half.ok());
  const Eigen::Vector3d p_C(-0.2, 0.1, 1.1);
  const Eigen::Vector2d full = *camera.Project(p_C), small = *half->Project(p_C);
  // The same point in the image, measured in normalised coordinates.
  EXPECT_TRUE(camera.ToNormalized(full).isApprox(half->ToNormalized(small), 1e-6));
  EXPECT_NEAR(half->HorizontalFov(), camera.HorizontalFov(), 1e-9);
}

TEST(PinholeCameraTest, NormalisedCoordinatesCoverTheImage) {
  const PinholeCamera camera = D435i();
  EXPECT_TRUE(camera.ToNormalized(Eigen::Vector2d(-0.5, -0.5)).isApprox(Eigen::Vector2d(0, 0)));
  EXPECT_TRUE(camera.ToNormalized(Eigen::Vector2d(639.5, 359.5)).isApprox(Eigen::Vector2d(1, 1)));
  const Eigen::Vector2d pixel(123.4, 56.7);
  EXPECT_TRUE(camera.FromNormalized(camera.ToNormalized(pixel)).isApprox(pixel, 1e-12));
  EXPECT_TRUE(camera.Contains(Eigen::Vector2d(0, 0)));
  EXPECT_FALSE(camera.Contains(Eigen::Vector2d(639.6, 10)));
}

TEST(PinholeCameraTest, FieldOfViewConstructor) {
  absl::StatusOr<PinholeCamera> camera =
      PinholeCamera::FromHorizontalFov(640, 360, 69.0 * M_PI / 180);
  ASSERT_TRUE(camera.ok());
  EXPECT_NEAR(camera->HorizontalFov(), 69.0 * M_PI / 180, 1e-6);
  EXPECT_FALSE(PinholeCamera::FromHorizontalFov(640, 360, 0).ok());
}

TEST(PinholeCameraTest, InvalidIntrinsicsNameTheField) {
  absl::StatusOr<PinholeCamera> bad = PinholeCamera::Create(640, 0, 500, 500, 320, 240);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("height=0"), std::string::npos);
  bad = PinholeCamera::Create(640, 480, -1, 500, 320, 240);
  EXPECT_NE(bad.status().message().find("fx=-1"), std::string::npos);
  EXPECT_FALSE(PinholeCamera::Create(640, 480, 500, 500, std::nan(""), 240).ok());
  EXPECT_FALSE(D435i().Rescaled(0, 10).ok());
}

}  // namespace
}  // namespace p2a
