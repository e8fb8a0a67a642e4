// The RGB field on a rendered simulated scene: frames join one by one with training in between,
// and the depth it renders for held-out views matches the scene's. Also the field's checks.
#include "server/field/nerf/rgb_field.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <opencv2/core.hpp>

#include "common/geometry/scan_planner.h"
#include "sim/renderer.h"
#include "sim/scenario.h"

namespace p2a {
namespace {

TEST(RgbFieldTest, RejectsBadArguments) {
  const Eigen::AlignedBox3d ws(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.5, 0.5, 0.3));
  EXPECT_FALSE(RgbField::Create(ws, 0).ok());
  EXPECT_FALSE(RgbField::Create(ws, RgbField::kMaxPrompts + 1).ok());
  EXPECT_FALSE(RgbField::Create(Eigen::AlignedBox3d(), 1).ok());
  RgbFieldOptions bad;
  bad.schedule.rays = 0;
  EXPECT_FALSE(RgbField::Create(ws, 1, bad).ok());
  RgbFieldOptions small;
  small.model.model = nerf::ModelSize::kTiny;
  small.model.log2_table = 10;
  small.model.rel_log2_table = 10;
  small.model.finest_cell_m = 0.05f;
  absl::StatusOr<std::unique_ptr<RgbField>> field = RgbField::Create(ws, 1, small);
  ASSERT_TRUE(field.ok()) << field.status();
  EXPECT_FALSE((*field)->Train(1).ok());  // no frames yet
  EXPECT_FALSE((*field)->AddMask(0, 0, {}).ok());
  PosedFrame frame;
  frame.camera = *PinholeCamera::Create(8, 8, 8, 8, 3.5, 3.5);
  EXPECT_FALSE((*field)->AddFrame(frame).ok());  // no colour
  frame.color = cv::Mat(8, 8, CV_8UC3, cv::Scalar(10, 20, 30));
  ASSERT_TRUE((*field)->AddFrame(frame).ok());
  EXPECT_FALSE((*field)->AddMask(0, 1, std::vector<float>(64, 0.f)).ok());  // no prompt 1
  EXPECT_FALSE((*field)->AddMask(0, 0, std::vector<float>(63, 0.f)).ok());  // wrong size
  EXPECT_TRUE((*field)->AddMask(0, 0, std::vector<float>(64, 0.f)).ok());
}

// A CUDA field that cannot start says why in the status the session reports: the failed CUDA
// call and its error text, not only that CUDA is unavailable.
TEST(RgbFieldTest, CudaFieldThatCannotStartSaysWhy) {
  const Eigen::AlignedBox3d ws(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.5, 0.5, 0.3));
  RgbFieldOptions options;
  options.device = ComputeDevice::kCuda;
  std::string why;
  nerf::NerfConfig config = options.model;
  config.box = RgbField::FieldBox(ws, options);
  if (nerf::MakeCudaNerfTrainer(config, &why) != nullptr) GTEST_SKIP() << "a CUDA device is here";
  const absl::Status status = RgbField::Create(ws, 1, options).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kFailedPrecondition);
  ASSERT_FALSE(why.empty());
  EXPECT_NE(status.message().find(why), std::string_view::npos) << status;
}

// The depth a cloud shows in one of its views: its points from that view fill their stride
// blocks at their camera z (the nearest where two meet), other views' points leave no trace.
TEST(RgbFieldTest, RenderedDepthFillsTheViewsBlocksFromItsOwnPoints) {
  const PinholeCamera camera = *PinholeCamera::Create(16, 16, 20, 20, 7.5, 7.5);
  const CameraPose pose;  // identity: camera frame = world frame
  PointCloud cloud;
  std::vector<float>& views = cloud.channels["view"];
  auto add = [&](double u, double v, double z, int view) {
    cloud.points.push_back(camera.Unproject(Eigen::Vector2d(u, v), z).cast<float>());
    cloud.colors_rgb.push_back({0, 0, 0});
    views.push_back(static_cast<float>(view));
  };
  add(4, 4, 0.5, 0);
  add(4, 4, 0.4, 0);    // nearer, same block
  add(12, 12, 0.7, 1);  // another view's
  const cv::Mat depth = RgbField::RenderedDepth(cloud, 0, camera, pose, 4);
  ASSERT_EQ(depth.type(), CV_32FC1);
  ASSERT_EQ(depth.size(), cv::Size(16, 16));
  for (int y = 2; y < 6; ++y) {
    for (int x = 2; x < 6; ++x) EXPECT_NEAR(depth.at<float>(y, x), 0.4f, 1e-6) << x << "," << y;
  }
  EXPECT_EQ(depth.at<float>(1, 1), 0.f);
  EXPECT_EQ(depth.at<float>(6, 6), 0.f);
  EXPECT_EQ(depth.at<float>(12, 12), 0.f);
  EXPECT_EQ(cv::countNonZero(depth), 16);
}

// The default model's acceptance criterion: after the default 300 iterations, the held-out median
// depth error is under 5 mm. Slow (7 minutes on the 2-core VM, 2.1 mm on 2026-12-14), so CI
// skips it.
TEST(RgbFieldTest, HeldOutDepthOfASimulatedScene) {
  if (std::getenv("P2A_SLOW_TESTS") == nullptr) {
    GTEST_SKIP() << "slow (about 7 min on 2 cores): set P2A_SLOW_TESTS=1 to run it";
  }
  absl::StatusOr<sim::Scenario> scenario = sim::LoadBuiltinScenario("office_supplies");
  ASSERT_TRUE(scenario.ok()) << scenario.status();
  const Eigen::AlignedBox3d ws = scenario->scene.workspace_W();
  ScanOptions scan = ScanOptionsForWorkspace(ws.min(), ws.max());
  absl::StatusOr<std::vector<CameraPose>> poses = PlanScan(scan);
  absl::StatusOr<std::vector<CameraPose>> held_out = PlanEvaluationViews(scan);
  ASSERT_TRUE(poses.ok() && held_out.ok());
  const PinholeCamera camera = *D435iColorCamera(160, 90);
  // The defaults: 300 iterations (200 geometry, then 100 joint) of 4096 rays.
  const RgbFieldOptions options;
  absl::StatusOr<std::unique_ptr<RgbField>> field = RgbField::Create(ws, 1, options);
  ASSERT_TRUE(field.ok()) << field.status();
  const auto start = std::chrono::steady_clock::now();
  // Frames arrive one at a time; training runs between arrivals, as during a scan.
  for (const CameraPose& pose : *poses) {
    absl::StatusOr<sim::RenderedView> view = sim::Render(scenario->scene, camera, pose);
    ASSERT_TRUE(view.ok());
    PosedFrame frame;
    frame.color = view->color;
    frame.camera = camera;
    frame.pose = pose;
    ASSERT_TRUE((*field)->AddFrame(frame).ok());
    ASSERT_TRUE((*field)->Train(5).ok());
  }
  while (!(*field)->done()) {
    ASSERT_TRUE((*field)->Train(50).ok());
    std::printf("iteration %d: loss %.4f, occupied %.3f, samples %lld\n", (*field)->iteration(),
                (*field)->last_stats().loss_rgb, (*field)->trainer().OccupiedFraction(),
                static_cast<long long>((*field)->last_stats().samples));
  }
  EXPECT_TRUE((*field)->done());
  const double train_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::vector<double> errors;
  // P2A_NERF_EVAL_TRAINING_VIEWS=1 measures the training views instead (a diagnosis: is the
  // field wrong where it was trained, or only between the views?).
  const std::vector<CameraPose>& eval =
      std::getenv("P2A_NERF_EVAL_TRAINING_VIEWS") != nullptr ? *poses : *held_out;
  for (const CameraPose& pose : eval) {
    std::vector<double> signed_err;
    sim::RenderOptions depth_only;
    depth_only.color = false;
    absl::StatusOr<sim::RenderedView> truth =
        sim::Render(scenario->scene, camera, pose, depth_only);
    ASSERT_TRUE(truth.ok());
    absl::StatusOr<nerf::RenderResult> r = (*field)->Render(camera, pose);
    ASSERT_TRUE(r.ok());
    for (int y = 0; y < camera.height(); ++y) {
      for (int x = 0; x < camera.width(); ++x) {
        const float z = truth->depth.at<float>(y, x);
        if (z <= 0.f) continue;
        // Only what lies in the workspace: the table beyond it is outside the field's box.
        const Eigen::Vector3d p_W = pose.CameraToWorld(camera.Unproject(Eigen::Vector2d(x, y), z));
        if (!ws.contains(p_W)) continue;
        const int i = y * camera.width() + x;
        errors.push_back(r->opacity[i] > 0.5f ? std::fabs(r->depth_z[i] - z) : 1.0);
        if (r->opacity[i] > 0.5f) signed_err.push_back(r->depth_z[i] - z);
      }
    }
    std::sort(signed_err.begin(), signed_err.end());
    if (!signed_err.empty())
      std::printf("view: %zu opaque pixels, signed depth error p10 %.1f p50 %.1f p90 %.1f mm\n",
                  signed_err.size(), 1e3 * signed_err[signed_err.size() / 10],
                  1e3 * signed_err[signed_err.size() / 2],
                  1e3 * signed_err[signed_err.size() * 9 / 10]);
  }
  {
    std::vector<double> op;
    for (double e : errors)
      if (e < 0.99) op.push_back(e);
    std::sort(op.begin(), op.end());
    std::printf("opaque (> 0.5) %zu of %zu pixels, their median error %.2f mm\n", op.size(),
                errors.size(), op.empty() ? 0.0 : 1e3 * op[op.size() / 2]);
  }
  ASSERT_GT(errors.size(), 1000u);
  std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
  const double median = errors[errors.size() / 2];
  std::printf(
      "office_supplies 160x90: %d iterations x %d rays in %.1f s, median depth error %.2f mm "
      "over %zu pixels\n",
      (*field)->total_iterations(), options.schedule.rays, train_s, 1e3 * median, errors.size());
  EXPECT_LT(median, 0.005);
  absl::StatusOr<PointCloud> cloud = (*field)->ExtractCloud();
  ASSERT_TRUE(cloud.ok());
  EXPECT_GT(cloud->size(), 1000u);
  EXPECT_EQ(cloud->channels.at("relevancy_0").size(), cloud->size());
  EXPECT_EQ(cloud->channels.at("view").size(), cloud->size());
}

}  // namespace
}  // namespace p2a
