#include "server/field/answer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>

#include "server/field/single_view.h"

namespace p2a {
namespace {

// A flat patch of points on z = 0 around centre, with constant relevancy.
void AddPatch(PointCloud* cloud, Eigen::Vector3f centre, float half_m, float relevancy) {
  for (float x = -half_m; x <= half_m + 1e-6f; x += 0.004f) {
    for (float y = -half_m; y <= half_m + 1e-6f; y += 0.004f) {
      cloud->points.push_back(centre + Eigen::Vector3f(x, y, 0));
      cloud->channels["relevancy_0"].push_back(relevancy);
    }
  }
}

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

// A view from `eye` looking at the origin whose answer lies offset_px right of answer_W.
ViewAnswer View(Eigen::Vector3d eye, const Eigen::Vector3f& answer_W, double offset_px) {
  ViewAnswer view;
  view.camera = *PinholeCamera::FromHorizontalFov(640, 360, 1.2);
  view.pose = LookAt(eye, Eigen::Vector3d::Zero());
  const Eigen::Vector2d pixel =
      *view.camera.Project(view.pose.WorldToCamera(answer_W.cast<double>()));
  view.points_normalized = {view.camera.ToNormalized(pixel + Eigen::Vector2d(offset_px, 0))};
  return view;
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
