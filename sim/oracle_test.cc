#include "sim/oracle.h"

#include <gtest/gtest.h>

#include <cmath>

#include "sim/scan_planner.h"
#include "sim/test_scenes.h"

namespace p2a::sim {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;
using Kind = OracleAnswer::Kind;

class OracleTest : public ::testing::Test {
 protected:
  OracleTest()
      : scenario_(ParseScenarioJson(test_scenes::TwoObjectScenario(), "test").value()),
        camera_(D435iColorCamera(320, 180).value()),
        pose_(LookAt(Vector3d(0.2, -0.1, 0.45), Vector3d(0.52, -0.02, 0.03), Vector3d::UnitZ())),
        view_(ViewGroundTruth::Compute(scenario_.scene, camera_, pose_).value()) {}

  const Prompt& prompt() const { return scenario_.prompts[0]; }

  OracleAnswer Ask(OracleOptions options, uint64_t seed, const ViewGroundTruth* view = nullptr) {
    options.seed = seed;
    return Oracle(scenario_.scene, options).Answer(prompt(), view ? *view : view_);
  }

  Scenario scenario_;
  PinholeCamera camera_;
  CameraPose pose_;
  ViewGroundTruth view_;
};

TEST_F(OracleTest, BothPartsAreVisibleInTheTestView) {
  const OracleOptions o;
  EXPECT_TRUE(PartVisible(view_, prompt().target_labels[0], o));
  EXPECT_TRUE(PartVisible(view_, prompt().confuser_labels[0], o));
  EXPECT_NEAR(view_.VisibleFraction(prompt().target_labels[0]), 1.0, 1e-9);
}

TEST_F(OracleTest, WithoutNoiseOrConfusionEveryAnswerIsRight) {
  OracleOptions o;
  o.pixel_noise_px = 0;
  o.confusion_probability = 0;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    const OracleAnswer a = Ask(o, seed);
    ASSERT_EQ(a.kind, Kind::kTarget);
    ASSERT_EQ(a.points.size(), 1u);
    EXPECT_TRUE(AnswerIsCorrect(scenario_.scene, prompt(), a, camera_, pose_));
  }
}

TEST_F(OracleTest, RepeatsItselfForASeedAndVariesAcrossSeeds) {
  const OracleOptions o;
  const OracleAnswer a = Ask(o, 42), b = Ask(o, 42), c = Ask(o, 43);
  ASSERT_EQ(a.points.size(), b.points.size());
  for (size_t i = 0; i < a.points.size(); ++i) EXPECT_EQ(a.points[i], b.points[i]);
  EXPECT_NE(a.points.front(), c.points.front());
  // The one-call form computes the same view and so gives the same answer.
  OracleOptions seeded = o;
  seeded.seed = 42;
  const OracleAnswer d = Oracle(scenario_.scene, seeded).Answer(prompt(), camera_, pose_).value();
  EXPECT_EQ(d.points.front(), a.points.front());
}

TEST_F(OracleTest, ConfusionRateFollowsTheSetting) {
  OracleOptions o;
  o.confusion_probability = 0.3;
  const int n = 3000;
  int confused = 0;
  for (int seed = 0; seed < n; ++seed) {
    const OracleAnswer a = Ask(o, seed);
    if (a.kind == Kind::kConfused) {
      ++confused;
      EXPECT_EQ(a.aimed_labels, prompt().confuser_labels);
    } else {
      EXPECT_EQ(a.kind, Kind::kTarget);
    }
  }
  const double sd = std::sqrt(0.3 * 0.7 / n);
  EXPECT_NEAR(static_cast<double>(confused) / n, 0.3, 4 * sd);
}

TEST_F(OracleTest, PixelNoiseFollowsTheSettingScaledToTheImage) {
  OracleOptions o;
  o.confusion_probability = 0;
  o.pixel_noise_px = 8;  // at 640 px; this camera is 320 px wide, so 4 px here
  const int n = 3000;
  double sum2 = 0, sum = 0;
  int count = 0;
  for (int seed = 0; seed < n; ++seed) {
    const OracleAnswer a = Ask(o, seed);
    const Vector2d error = camera_.FromNormalized(a.points[0]) - a.aimed_pixels[0];
    for (int axis = 0; axis < 2; ++axis) {
      sum += error[axis];
      sum2 += error[axis] * error[axis];
      ++count;
    }
  }
  const double mean = sum / count;
  EXPECT_NEAR(mean, 0, 0.2);
  EXPECT_NEAR(std::sqrt(sum2 / count - mean * mean), 4.0, 0.15);
}

TEST_F(OracleTest, HiddenTargetPointsAtAConfuserOrSaysNotInImage) {
  OracleOptions o;
  o.min_visible_fraction = 1.5;  // no target can count as visible
  o.hidden_confuser_probability = 0.6;
  const int n = 3000;
  int confuser = 0;
  for (int seed = 0; seed < n; ++seed) {
    const OracleAnswer a = Ask(o, seed);
    ASSERT_TRUE(a.kind == Kind::kHiddenConfuser || a.kind == Kind::kNotInImage);
    if (a.kind == Kind::kHiddenConfuser) {
      ++confuser;
      EXPECT_EQ(a.points.size(), 1u);
    } else {
      EXPECT_TRUE(a.points.empty());
    }
  }
  EXPECT_NEAR(static_cast<double>(confuser) / n, 0.6, 4 * std::sqrt(0.24 / n));

  // Geometrically out of view: looking straight down at the ball, the crate is outside the image.
  const CameraPose down =
      LookAt(Vector3d(0.45, -0.12, 0.12), Vector3d(0.45, -0.12, 0), Vector3d::UnitX());
  const ViewGroundTruth view = ViewGroundTruth::Compute(scenario_.scene, camera_, down).value();
  EXPECT_EQ(view.unoccluded_pixels(prompt().target_labels[0]), 0);
  const OracleAnswer a = Ask(OracleOptions(), 1, &view);
  EXPECT_TRUE(a.kind == Kind::kHiddenConfuser || a.kind == Kind::kNotInImage);
}

TEST_F(OracleTest, NeverAnswersOutsideTheImage) {
  // The crate straddles the image's left edge and the noise is huge, so many points would fall
  // outside: every one must still lie in [0, 1].
  const CameraPose edge =
      LookAt(Vector3d(0.3, -0.35, 0.4), Vector3d(0.64, -0.1, 0.0), Vector3d::UnitZ());
  const ViewGroundTruth view = ViewGroundTruth::Compute(scenario_.scene, camera_, edge).value();
  OracleOptions o;
  o.pixel_noise_px = 200;
  o.min_visible_fraction = 0;
  int answered = 0;
  for (int seed = 0; seed < 2000; ++seed) {
    const OracleAnswer a = Ask(o, seed, &view);
    for (const Vector2d& p : a.points) {
      ++answered;
      ASSERT_GE(p.x(), 0);
      ASSERT_LE(p.x(), 1);
      ASSERT_GE(p.y(), 0);
      ASSERT_LE(p.y(), 1);
    }
  }
  EXPECT_GT(answered, 1000);
}

TEST_F(OracleTest, PresetsOrderTheirDifficulty) {
  const OracleOptions easy = OraclePreset("easy").value();
  const OracleOptions normal = OraclePreset("default").value();
  const OracleOptions hard = OraclePreset("hard").value();
  EXPECT_LT(easy.pixel_noise_px, normal.pixel_noise_px);
  EXPECT_LT(normal.pixel_noise_px, hard.pixel_noise_px);
  EXPECT_LT(easy.confusion_probability, normal.confusion_probability);
  EXPECT_LT(normal.confusion_probability, hard.confusion_probability);
  EXPECT_DOUBLE_EQ(normal.latency_s, 1.5);
  EXPECT_NE(OraclePreset("medium").status().message().find("medium"), std::string::npos);
}

TEST(MolmoTextTest, FormatsPointsInPercent) {
  OracleAnswer a;
  a.kind = Kind::kTarget;
  a.points = {Vector2d(0.615, 0.477)};
  EXPECT_EQ(ToMolmoV1Text(a, "the \"red\" mug"),
            "<point x=\"61.5\" y=\"47.7\" alt=\"the &quot;red&quot; mug\">the &quot;red&quot; "
            "mug</point>");
  a.points.push_back(Vector2d(0.1, 0.9));
  EXPECT_EQ(ToMolmoV1Text(a, "mugs"),
            "<points x1=\"61.5\" y1=\"47.7\" x2=\"10.0\" y2=\"90.0\" alt=\"mugs\">mugs</points>");
  a.points.clear();
  a.kind = Kind::kNotInImage;
  EXPECT_EQ(ToMolmoV1Text(a, "mug"), "There are none.");
}

}  // namespace
}  // namespace p2a::sim
