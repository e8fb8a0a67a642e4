// The gripper model, the Panda poses derived from a grasp, graspnet's array, the friction-cone
// test and non-maximum suppression.
#include "server/grasp/gripper.h"

#include <gtest/gtest.h>

#include "server/grasp/grasp.h"

namespace p2a::grasp {
namespace {

Eigen::Matrix3d Rz(double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// A top-down grasp at (0.5, 0.1, 0.05): approach -z, closing along world y.
Grasp TopDownGrasp() {
  Eigen::Matrix3d R;
  R.col(0) = -Eigen::Vector3d::UnitZ();
  R.col(1) = Eigen::Vector3d::UnitY();
  R.col(2) = R.col(0).cross(R.col(1));
  Grasp g;
  g.X_WG = RigidTransform(R, Eigen::Vector3d(0.5, 0.1, 0.05));
  g.width_m = 0.03;
  g.depth_m = 0.02;
  g.height_m = 0.021;
  g.quality = 0.7;
  g.robot = RobotPosesFor(FrankaHand(), g.X_WG, g.depth_m, 0.1);
  return g;
}

TEST(GripperTest, FrankaHandIsValidAndBadGrippersNameTheField) {
  EXPECT_TRUE(FrankaHand().Validate().ok());
  GripperModel g = FrankaHand();
  g.finger_length_m = -0.01;
  EXPECT_NE(g.Validate().message().find("gripper.finger_length_m"), std::string::npos);
  g = FrankaHand();
  g.palm_width_m = 0.05;  // narrower than the open fingers
  EXPECT_NE(g.Validate().message().find("gripper.palm_width_m"), std::string::npos);
}

TEST(GripperTest, TcpAndFlangeFollowTheFrankaConvention) {
  const GripperModel hand = FrankaHand();
  const Grasp g = TopDownGrasp();
  // TCP: on the closing line, the fingertips 9 mm beyond it; its z is the approach, its y the
  // closing direction.
  EXPECT_TRUE(g.robot.X_WT.translation().isApprox(Eigen::Vector3d(0.5, 0.1, 0.05 - 0.011), 1e-9));
  EXPECT_TRUE(g.robot.X_WT.rotation().col(2).isApprox(-Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(g.robot.X_WT.rotation().col(1).isApprox(Eigen::Vector3d::UnitY()));
  // Flange: 0.1034 m behind the TCP along its z, yawed +45 degrees back about it.
  const RigidTransform X_FT = g.robot.X_WF.inverse() * g.robot.X_WT;
  EXPECT_NEAR(X_FT.translation().z(), 0.1034, 1e-12);
  EXPECT_NEAR(X_FT.translation().head<2>().norm(), 0, 1e-12);
  EXPECT_TRUE(X_FT.rotation().isApprox(Rz(-M_PI / 4), 1e-12));
  EXPECT_NEAR(g.robot.X_WF.translation().z(), 0.039 + 0.1034, 1e-9);
  // Pre-grasp: 0.1 m back along the approach, same orientation.
  EXPECT_TRUE(g.robot.X_WT_pregrasp.translation().isApprox(
      g.robot.X_WT.translation() + Eigen::Vector3d(0, 0, 0.1), 1e-9));
  EXPECT_TRUE(g.robot.X_WT_pregrasp.rotation().isApprox(g.robot.X_WT.rotation()));
  EXPECT_DOUBLE_EQ(hand.max_opening_m, 0.08);
}

TEST(GripperTest, GraspnetArrayLayout) {
  const Grasp g = TopDownGrasp();
  const std::array<float, 17> row = ToGraspnetArray(g, 3);
  EXPECT_FLOAT_EQ(row[0], 0.7f);
  EXPECT_FLOAT_EQ(row[1], 0.03f);
  EXPECT_FLOAT_EQ(row[2], 0.021f);
  EXPECT_FLOAT_EQ(row[3], 0.02f);
  // Row-major rotation: row 0 is (R00, R01, R02); R's first column is the approach (0, 0, -1).
  EXPECT_FLOAT_EQ(row[4 + 0], 0.f);
  EXPECT_FLOAT_EQ(row[4 + 6], -1.f);  // R(2, 0)
  EXPECT_FLOAT_EQ(row[4 + 4], 1.f);   // R(1, 1)
  EXPECT_FLOAT_EQ(row[13], 0.5f);
  EXPECT_FLOAT_EQ(row[14], 0.1f);
  EXPECT_FLOAT_EQ(row[15], 0.05f);
  EXPECT_FLOAT_EQ(row[16], 3.f);
}

TEST(FrictionConeTest, LowestCoefficientThatHoldsTheContacts) {
  const std::vector<double> mus = {0.2, 0.5, 1.0};
  const Eigen::Vector3d a(0, -0.01, 0), b(0, 0.01, 0);
  // Opposed normals along the closing line: the tightest cone holds.
  EXPECT_EQ(LowestFrictionInCone(a, {0, -1, 0}, b, {0, 1, 0}, mus), 0.2);
  // Normals 30 degrees off the line need tan(30) = 0.58 < 1.0.
  const Eigen::Vector3d tilted(0, std::cos(M_PI / 6), std::sin(M_PI / 6));
  EXPECT_EQ(LowestFrictionInCone(a, -tilted, b, tilted, mus), 1.0);
  // 60 degrees: outside every cone. Normals pointing inward (a finger pulling): outside too.
  const Eigen::Vector3d steep(0, std::cos(M_PI / 3), std::sin(M_PI / 3));
  EXPECT_FALSE(LowestFrictionInCone(a, -steep, b, steep, mus).has_value());
  EXPECT_FALSE(LowestFrictionInCone(a, {0, 1, 0}, b, {0, -1, 0}, mus).has_value());
}

TEST(NmsTest, SymmetricGraspsAreOneAndDistinctOnesStay) {
  const Grasp a = TopDownGrasp();
  Grasp flipped = a;  // the same grasp turned half about its approach
  flipped.X_WG = a.X_WG * RigidTransform(Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix(),
                                         Eigen::Vector3d::Zero());
  EXPECT_NEAR(GripperAngle(a.X_WG.rotation(), flipped.X_WG.rotation()), 0, 1e-9);
  Grasp turned = a;  // closing along x instead of y
  turned.X_WG = RigidTransform(Rz(M_PI / 2) * a.X_WG.rotation(), a.X_WG.translation());
  Grasp moved = a;
  moved.X_WG =
      RigidTransform(a.X_WG.rotation(), a.X_WG.translation() + Eigen::Vector3d(0.02, 0, 0));
  const std::vector<Grasp> kept = SuppressNonMaxima({a, flipped, turned, moved}, 0.01, 0.5);
  ASSERT_EQ(kept.size(), 3u);
  EXPECT_TRUE(kept[1].X_WG.IsApprox(turned.X_WG));
  EXPECT_TRUE(kept[2].X_WG.IsApprox(moved.X_WG));
}

}  // namespace
}  // namespace p2a::grasp
