#include "common/pointing/relevancy_mask.h"

#include <gtest/gtest.h>

#include <cmath>

namespace p2a {
namespace {

TEST(RelevancyMaskTest, GaussianPeakAndWidth) {
  // The centre of pixel (100, 50) in a 640x360 image.
  const Eigen::Vector2d p((100 + 0.5) / 640, (50 + 0.5) / 360);
  const std::vector<float> mask = RelevancyMask({p}, 640, 360, MaskSigmaPx(640));
  EXPECT_FLOAT_EQ(mask[50 * 640 + 100], 1.f);
  EXPECT_NEAR(mask[50 * 640 + 104], std::exp(-0.5), 1e-6);  // one sigma away
  EXPECT_NEAR(mask[54 * 640 + 100], std::exp(-0.5), 1e-6);
  EXPECT_EQ(mask[50 * 640 + 140], 0.f);  // far away: exactly zero
}

TEST(RelevancyMaskTest, SigmaScalesWithResolution) {
  EXPECT_DOUBLE_EQ(MaskSigmaPx(640), 4.0);
  EXPECT_DOUBLE_EQ(MaskSigmaPx(320), 2.0);
  EXPECT_DOUBLE_EQ(MaskSigmaPx(1280), 8.0);
}

TEST(RelevancyMaskTest, PointsCombineByMax) {
  const Eigen::Vector2d a((10 + 0.5) / 64, 0.5), b((13 + 0.5) / 64, 0.5);
  const std::vector<float> mask = RelevancyMask({a, b}, 64, 1, 2.0);
  EXPECT_FLOAT_EQ(mask[10], 1.f);
  EXPECT_FLOAT_EQ(mask[13], 1.f);
  EXPECT_LE(mask[11], 1.f);
  EXPECT_NEAR(mask[11], std::max(std::exp(-1.0 / 8), std::exp(-4.0 / 8)), 1e-6);
}

TEST(RelevancyMaskTest, ValueAtMatchesTheRasterAndInterpolates) {
  const std::vector<Eigen::Vector2d> points = {{0.3, 0.4}, {0.71, 0.2}};
  const std::vector<float> mask = RelevancyMask(points, 640, 360, 4.0);
  for (const auto& [u, v] : std::vector<std::pair<int, int>>{{191, 143}, {455, 71}, {300, 300}}) {
    EXPECT_NEAR(MaskValueAt(points, 640, 360, u, v, 4.0), mask[v * 640 + u], 1e-6);
  }
  // Between pixel centres: the Gaussian itself, half a pixel off the point's centre.
  const double cu = 0.3 * 640 - 0.5, cv = 0.4 * 360 - 0.5;
  EXPECT_NEAR(MaskValueAt(points, 640, 360, cu + 0.5, cv, 4.0), std::exp(-0.25 / 32), 1e-12);
  EXPECT_EQ(MaskValueAt({}, 640, 360, cu, cv, 4.0), 0.0);
}

TEST(RelevancyMaskTest, QuantizesTo255Steps) {
  EXPECT_EQ(QuantizeMask({0.f, 1.f, 0.5f, 2.f, -1.f, 0.001f}),
            (std::vector<uint8_t>{0, 255, 128, 255, 0, 0}));
}

TEST(RelevancyMaskTest, NotInImageIsAllZero) {
  const std::vector<float> mask = RelevancyMask({}, 32, 16, 2.0);
  ASSERT_EQ(mask.size(), 512u);
  for (float m : mask) EXPECT_EQ(m, 0.f);
}

TEST(RelevancyMaskTest, PointsAtTheBorderStayInside) {
  const std::vector<float> mask = RelevancyMask({{0.0, 0.0}, {1.0, 1.0}}, 32, 16, 2.0);
  EXPECT_GT(mask[0], 0.9f);
  EXPECT_GT(mask[32 * 16 - 1], 0.9f);
}

}  // namespace
}  // namespace p2a
