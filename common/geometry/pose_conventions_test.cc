#include "common/geometry/pose_conventions.h"

#include <gtest/gtest.h>

namespace p2a {
namespace {

CameraPose ExamplePose() {
  return LookAt(Eigen::Vector3d(0.4, -0.5, 0.55), Eigen::Vector3d(0.02, 0.01, 0.05));
}

TEST(PoseConventionsTest, OpenGlRoundTripAndAxes) {
  const CameraPose pose = ExamplePose();
  const Eigen::Matrix4d gl = CameraPoseToOpenGl(pose);
  // OpenGL cameras look along -z and have y up.
  const Eigen::Vector3d gl_y = gl.col(1).head<3>(), gl_z = gl.col(2).head<3>();
  EXPECT_TRUE((-gl_z).isApprox(pose.forward_W(), 1e-12));
  EXPECT_TRUE(gl_y.isApprox(-pose.X_WC().rotation().col(1), 1e-12));
  EXPECT_TRUE(gl.col(3).head<3>().isApprox(pose.position_W(), 1e-12));
  absl::StatusOr<CameraPose> back = CameraPoseFromOpenGl(gl);
  ASSERT_TRUE(back.ok());
  EXPECT_TRUE(back->X_WC().IsApprox(pose.X_WC(), 1e-12));
}

TEST(PoseConventionsTest, LlffRoundTripAndAxes) {
  LlffCamera camera;
  camera.pose = ExamplePose();
  camera.height = 360;
  camera.width = 640;
  camera.focal = 460;
  camera.near = 0.1;
  camera.far = 2.0;
  const std::array<double, 17> row = LlffCameraToRow(camera);
  // LLFF's first rotation column is "down" (our +y), its third "backwards" (our -z).
  const Eigen::Matrix3d& R = camera.pose.X_WC().rotation();
  EXPECT_NEAR(row[0], R(0, 1), 1e-12);
  EXPECT_NEAR(row[2], -R(0, 2), 1e-12);
  EXPECT_EQ(row[4], 360);
  EXPECT_EQ(row[9], 640);
  EXPECT_EQ(row[14], 460);
  absl::StatusOr<LlffCamera> back = LlffCameraFromRow(row);
  ASSERT_TRUE(back.ok());
  EXPECT_TRUE(back->pose.X_WC().IsApprox(camera.pose.X_WC(), 1e-12));
  EXPECT_EQ(back->width, 640);
  EXPECT_EQ(back->far, 2.0);
  EXPECT_FALSE(LlffCameraFromRow(std::vector<double>(12, 0.0)).ok());
}

TEST(PoseConventionsTest, RedwoodLogRoundTrip) {
  std::vector<RedwoodLogEntry> entries(2);
  entries[0].metadata = {0, 0, 1};
  entries[0].pose = ExamplePose();
  entries[1].metadata = {1, 1, 2};
  entries[1].pose = LookAt(Eigen::Vector3d(-0.3, 0.4, 0.5), Eigen::Vector3d::Zero());
  absl::StatusOr<std::vector<RedwoodLogEntry>> back = ParseRedwoodLog(FormatRedwoodLog(entries));
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->size(), 2u);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ((*back)[i].metadata, entries[i].metadata);
    EXPECT_TRUE((*back)[i].pose.X_WC().IsApprox(entries[i].pose.X_WC(), 1e-8));
  }
}

TEST(PoseConventionsTest, RedwoodLogErrorsNameTheFrame) {
  absl::StatusOr<std::vector<RedwoodLogEntry>> bad = ParseRedwoodLog("0 0 1\n1 0 0 0\n");
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  bad = ParseRedwoodLog("0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 x\n0 0 0 1\n");
  EXPECT_NE(bad.status().message().find("frame 0"), std::string::npos) << bad.status();
}

TEST(PoseConventionsTest, PoseTxtRoundTrip) {
  const CameraPose pose = ExamplePose();
  absl::StatusOr<CameraPose> back = ParsePoseTxt(FormatPoseTxt(pose), "test");
  ASSERT_TRUE(back.ok());
  EXPECT_TRUE(back->X_WC().IsApprox(pose.X_WC(), 1e-8));
  EXPECT_NE(ParsePoseTxt("1 0 0", "frame-1.pose.txt").status().message().find("frame-1.pose.txt"),
            std::string::npos);
}

}  // namespace
}  // namespace p2a
