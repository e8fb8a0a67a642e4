#include "server/field/answer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>

#include "server/field/answer_test_util.h"
#include "server/field/single_view.h"

namespace p2a {
namespace {

using testing::AddPatch;
using testing::View;

TEST(FindAnswerTest, BestPointAndModes) {
  PointCloud cloud;
  AddPatch(&cloud, {0, 0, 0}, 0.1f, 0.0f);                 // the table
  AddPatch(&cloud, {0.05f, 0.02f, 0.05f}, 0.01f, 0.9f);    // the target part, raised
  AddPatch(&cloud, {-0.06f, -0.05f, 0.05f}, 0.02f, 0.6f);  // a larger confuser
  absl::StatusOr<FieldAnswer> answer = FindAnswer(cloud, "relevancy_0");
  ASSERT_TRUE(answer.ok()) << answer.status();
  // The middle of the target patch, and a point on it.
  EXPECT_LT((answer->best_W - Eigen::Vector3f(0.05f, 0.02f, 0.05f)).norm(), 0.002f);
  EXPECT_LE((answer->surface_W - Eigen::Vector3f(0.05f, 0.02f, 0.05f)).cwiseAbs().maxCoeff(),
            0.0101f);
  EXPECT_GT(answer->best_relevancy, 0.8f);
  ASSERT_EQ(answer->modes.size(), 2u);
  // The confuser covers four times the area at two thirds of the relevancy: more mass.
  EXPECT_LT((answer->modes[0].peak_W - Eigen::Vector3f(-0.06f, -0.05f, 0.05f)).norm(), 0.03f);
  EXPECT_NEAR(answer->modes[0].mass + answer->modes[1].mass, 1.f, 1e-5f);
  EXPECT_GT(answer->modes[0].mass, answer->modes[1].mass);

  AnswerOptions one;
  one.max_modes = 1;
  EXPECT_EQ(FindAnswer(cloud, "relevancy_0", one)->modes.size(), 1u);
}

// An RGB field's fog: a few points floating above the part with more relevancy than the part.
TEST(FindAnswerTest, SparseFillPrefersTheSupportedSurface) {
  PointCloud cloud;
  AddPatch(&cloud, {0.05f, 0.02f, 0.0f}, 0.04f, 0.5f);  // the target part's surface
  const Eigen::Vector3f fog(-0.04f, -0.03f, 0.05f);
  for (int i = 0; i < 4; ++i) {
    cloud.points.push_back(fog + Eigen::Vector3f(0.003f * i, 0, 0));
    cloud.channels["relevancy_0"].push_back(0.9f);
  }
  absl::StatusOr<FieldAnswer> plain = FindAnswer(cloud, "relevancy_0");
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_LT((plain->best_W - fog).norm(), 0.01f);  // the plain mean picks the fog
  AnswerOptions filled;
  filled.sparse_fill = 1.f;
  absl::StatusOr<FieldAnswer> answer = FindAnswer(cloud, "relevancy_0", filled);
  ASSERT_TRUE(answer.ok()) << answer.status();
  EXPECT_LT((answer->best_W - Eigen::Vector3f(0.05f, 0.02f, 0.f)).norm(), 0.004f);
  EXPECT_NEAR(answer->best_relevancy, 0.5f, 0.05f);
}

TEST(FindAnswerTest, ErrorsAndNothingRelevant) {
  PointCloud cloud;
  EXPECT_FALSE(FindAnswer(cloud, "relevancy_0").ok());
  AddPatch(&cloud, {0, 0, 0}, 0.02f, 0.f);
  EXPECT_EQ(FindAnswer(cloud, "relevancy_3").status().code(), absl::StatusCode::kInvalidArgument);
  absl::StatusOr<FieldAnswer> none = FindAnswer(cloud, "relevancy_0");
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->best_relevancy, 0.f);
  EXPECT_TRUE(none->modes.empty());
}

// A handle's loop: a vertical ring of radius 3 cm in the x-z plane around (0, 0, 0.05).
constexpr float kRingRadius = 0.03f;
PointCloud RingCloud() {
  PointCloud cloud;
  AddPatch(&cloud, {0, 0, 0}, 0.1f, 0.0f);
  for (int i = 0; i < 120; ++i) {
    const float a = 2 * static_cast<float>(M_PI) * i / 120;
    cloud.points.push_back({kRingRadius * std::cos(a), 0, 0.05f + kRingRadius * std::sin(a)});
    cloud.channels["relevancy_0"].push_back(0.8f);
  }
  return cloud;
}

TEST(FindAnswerTest, ViewsKeepTheAnswerOnARing) {
  const PointCloud cloud = RingCloud();
  const Eigen::Vector3f ring_centre(0, 0, 0.05f);
  auto off_ring = [&](const Eigen::Vector3f& p) {
    const Eigen::Vector3f r = p - ring_centre;
    return std::abs(std::hypot(r.x(), r.z()) - kRingRadius) + std::abs(r.y());
  };
  // Alone, the field's centroid falls into the loop.
  absl::StatusOr<FieldAnswer> alone = FindAnswer(cloud, "relevancy_0");
  ASSERT_TRUE(alone.ok()) << alone.status();
  EXPECT_GT(off_ring(alone->best_W), 0.02f);
  // With the views that pointed at the top of the loop, the answer sits on it, there.
  const Eigen::Vector3f top(0, 0, 0.05f + kRingRadius);
  std::vector<ViewAnswer> views = {View({0.1, -0.5, 0.4}, top, 1), View({-0.1, -0.5, 0.4}, top, -1),
                                   View({0, -0.5, 0.6}, top, 0)};
  absl::StatusOr<FieldAnswer> voted = FindAnswer(cloud, "relevancy_0", {}, views);
  ASSERT_TRUE(voted.ok()) << voted.status();
  EXPECT_LT(off_ring(voted->best_W), 0.004f);
  EXPECT_LT((voted->best_W - top).norm(), 0.01f);
  EXPECT_LT((voted->surface_W - top).norm(), 0.01f);
  EXPECT_GT(voted->vote, 0.5);
}

// FindAnswer's result to the bit, as the server gave it before the answer's switches existed.
struct GoldenMode {
  Eigen::Vector3f peak_W;
  float peak_relevancy, mass;
  size_t points;
};
struct GoldenAnswer {
  Eigen::Vector3f best_W, surface_W;
  float best_relevancy;
  double vote;
  std::vector<GoldenMode> modes;
};
void ExpectAnswer(const absl::StatusOr<FieldAnswer>& answer, const GoldenAnswer& golden) {
  ASSERT_TRUE(answer.ok()) << answer.status();
  EXPECT_EQ(answer->best_W, golden.best_W);
  EXPECT_EQ(answer->surface_W, golden.surface_W);
  EXPECT_EQ(answer->best_relevancy, golden.best_relevancy);
  EXPECT_EQ(answer->vote, golden.vote);
  ASSERT_EQ(answer->modes.size(), golden.modes.size());
  for (size_t m = 0; m < golden.modes.size(); ++m) {
    EXPECT_EQ(answer->modes[m].peak_W, golden.modes[m].peak_W) << m;
    EXPECT_EQ(answer->modes[m].peak_relevancy, golden.modes[m].peak_relevancy) << m;
    EXPECT_EQ(answer->modes[m].mass, golden.modes[m].mass) << m;
    EXPECT_EQ(answer->modes[m].points, golden.modes[m].points) << m;
  }
}

TEST(FindAnswerTest, TheDefaultsGiveTheSameAnswerAsBefore) {
  const testing::SpikeScene scene = testing::MakeSpikeScene();
  const Eigen::Vector3f surface(-0x1.eb851cp-5f, -0x1.999998p-5f, 0x1.99999ap-5f);
  const GoldenMode b{
      {-0x1.0624dcp-4f, -0x1.78d4fcp-5f, 0x1.99999ap-5f}, 0x1.666674p-1f, 0x1.961b16p-1f, 121};
  const GoldenMode a{
      {0x1.eb852p-5f, 0x1.eb852p-6f, 0x1.99999ap-5f}, 0x1.3c8258p-1f, 0x1.a793a8p-3f, 36};
  ExpectAnswer(
      FindAnswer(scene.cloud, "relevancy_0"),
      {{-0x1.eb8534p-5f, -0x1.9999acp-5f, 0x1.9999aep-5f}, surface, 0x1.666674p-1f, 0, {b, a}});
  const Eigen::Vector3f voted(-0x1.eb8524p-5f, -0x1.999998p-5f, 0x1.99999cp-5f);
  ExpectAnswer(FindAnswer(scene.cloud, "relevancy_0", {}, scene.views),
               {voted, surface, 0x1.666674p-1f, 0x1.f57f7a6da5ea3p-1, {b, a}});
  AnswerOptions filled;
  filled.sparse_fill = 1.f;
  const GoldenMode b_filled{b.peak_W, b.peak_relevancy, 1.f, 97};
  ExpectAnswer(FindAnswer(scene.cloud, "relevancy_0", filled, scene.views),
               {voted, surface, 0x1.666674p-1f, 0x1.f57f7a6da5ea3p-1, {b_filled}});
}

AnswerOptions Unsmoothed() {
  AnswerOptions options;
  options.smoothing = false;
  options.centroid = false;
  return options;
}

TEST(FindAnswerTest, UnsmoothedWithoutCentroidTheAnswerIsTheRawArgmax) {
  const testing::SpikeScene scene = testing::MakeSpikeScene();
  absl::StatusOr<FieldAnswer> answer = FindAnswer(scene.cloud, "relevancy_0", Unsmoothed());
  ASSERT_TRUE(answer.ok()) << answer.status();
  EXPECT_EQ(answer->best_W, scene.cloud.points[scene.spike]);
  EXPECT_EQ(answer->surface_W, scene.cloud.points[scene.spike]);
  EXPECT_EQ(answer->best_relevancy, 1.f);
  // The modes are those of the raw relevancy: A's 36 points hold the peak, B's 121 more mass.
  ASSERT_EQ(answer->modes.size(), 2u);
  EXPECT_EQ(answer->modes[0].points, 121u);
  EXPECT_EQ(answer->modes[1].peak_W, scene.cloud.points[scene.spike]);
}

// From the raw argmax (the spike on A), each option alone moves the answer its own way.
TEST(FindAnswerTest, EachOptionAloneMovesTheRawAnswer) {
  const testing::SpikeScene scene = testing::MakeSpikeScene();
  const Eigen::Vector3f spike = scene.cloud.points[scene.spike];
  // Smoothing: B's plateau wins over A's spike, at a point of B's.
  AnswerOptions options = Unsmoothed();
  options.smoothing = true;
  absl::StatusOr<FieldAnswer> answer = FindAnswer(scene.cloud, "relevancy_0", options);
  ASSERT_TRUE(answer.ok()) << answer.status();
  EXPECT_EQ(answer->best_W, answer->surface_W);
  EXPECT_LT((answer->best_W - scene.part_b).norm(), 0.02f);
  EXPECT_NEAR(answer->best_relevancy, 0.7f, 1e-5f);
  // The centroid: A's middle, off the spike.
  options = Unsmoothed();
  options.centroid = true;
  answer = FindAnswer(scene.cloud, "relevancy_0", options);
  ASSERT_TRUE(answer.ok()) << answer.status();
  EXPECT_LT((answer->best_W - scene.part_a).norm(), 0.001f);
  EXPECT_GT((answer->best_W - spike).norm(), 0.002f);
  // The views: B's point where they pointed, a cloud point without the centroid.
  answer = FindAnswer(scene.cloud, "relevancy_0", Unsmoothed(), scene.views);
  ASSERT_TRUE(answer.ok()) << answer.status();
  EXPECT_EQ(answer->best_W, answer->surface_W);
  EXPECT_LT((answer->best_W - scene.part_b).norm(), 0.003f);
  EXPECT_GT(answer->vote, 0.9);
  // The sparse fill weighs the raw relevancy down on A, whose ball is under half full.
  options = Unsmoothed();
  options.sparse_fill = 1.f;
  answer = FindAnswer(scene.cloud, "relevancy_0", options);
  ASSERT_TRUE(answer.ok()) << answer.status();
  EXPECT_LT((answer->best_W - scene.part_b).norm(), 0.02f);
  EXPECT_NEAR(answer->best_relevancy, 0.7f, 1e-5f);
}

TEST(AgreementTest, CountsViewsWhoseAnswerIsNear) {
  const Eigen::Vector3f p(0.01f, 0.02f, 0.03f);
  std::vector<ViewAnswer> views = {View({0.5, 0, 0.5}, p, 2), View({0, 0.5, 0.5}, p, 3),
                                   View({-0.5, 0, 0.5}, p, 40), View({0, -0.5, 0.5}, p, 1)};
  Agreement a = AgreementScore(p, views);
  EXPECT_EQ(a.views_seeing, 4);
  EXPECT_EQ(a.views_agreeing, 3);
  EXPECT_DOUBLE_EQ(a.score, 0.75);
  // A view whose depth shows something in front of the point does not see it.
  views[0].depth = cv::Mat(360, 640, CV_32FC1, cv::Scalar(0.2f));
  a = AgreementScore(p, views);
  EXPECT_EQ(a.views_seeing, 3);
  EXPECT_NEAR(a.score, 2.0 / 3.0, 1e-12);
  // "Not in image" in a view that sees the point disagrees.
  views[1].points_normalized.clear();
  EXPECT_NEAR(AgreementScore(p, views).score, 1.0 / 3.0, 1e-12);
}

TEST(SingleViewTest, UnprojectsWithTheMedianDepth) {
  ViewAnswer view;
  view.camera = *PinholeCamera::Create(64, 48, 50, 50, 31.5, 23.5);
  view.pose = CameraPose::FromWorldFromCamera(RigidTransform::FromTranslation({0, 0, 1}));
  view.depth = cv::Mat(48, 64, CV_32FC1, cv::Scalar(0.5f));
  view.depth.at<float>(24, 40) = 0.1f;  // one outlier in the window is outvoted
  view.depth.at<float>(23, 40) = 0.f;   // invalid pixels are skipped
  view.points_normalized = {view.camera.ToNormalized({40, 24})};
  const std::optional<Eigen::Vector3d> p = UnprojectSingleView(view);
  ASSERT_TRUE(p);
  EXPECT_TRUE(
      p->isApprox(Eigen::Vector3d((40 - 31.5) / 50 * 0.5, (24 - 23.5) / 50 * 0.5, 1.5), 1e-6));
  view.points_normalized.clear();
  EXPECT_FALSE(UnprojectSingleView(view));
}

}  // namespace
}  // namespace p2a
