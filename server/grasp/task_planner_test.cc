// The task planners on analytic clouds: a "tool" of two segments (a handle and a dangerous part)
// for the handover, and a held cylinder for the held object's footprint.
#include <gtest/gtest.h>

#include <cmath>

#include "absl/strings/match.h"
#include "server/grasp/clusters.h"
#include "server/grasp/handover.h"
#include "server/grasp/pick_place.h"

namespace p2a::grasp {
namespace {

using Eigen::Vector3d;

const Eigen::AlignedBox3d kWorkspace(Vector3d(0.3, -0.25, 0), Vector3d(0.8, 0.25, 0.3));

// A tool lying along `axis` from `handle_start`: 0.1 m of handle, then 0.1 m of blade (relevancy
// 1 in "relevancy_1"), as a line of points 2 mm apart, 1 cm above the table.
void AddTool(const Vector3d& handle_start, const Vector3d& axis, PointCloud* cloud) {
  std::vector<float>& danger = cloud->channels["relevancy_1"];
  for (double s = 0; s <= 0.2; s += 0.002) {
    cloud->points.push_back((handle_start + s * axis.normalized()).cast<float>());
    danger.push_back(s > 0.1 ? 1.f : 0.f);
  }
}

// A grasp from above on the handle's middle, closing across the tool.
RigidTransform TopDownGrasp(const Vector3d& at, const Vector3d& axis) {
  Eigen::Matrix3d R;
  R.col(0) = -Vector3d::UnitZ();
  R.col(1) = Vector3d::UnitZ().cross(axis.normalized());
  R.col(2) = R.col(0).cross(R.col(1));
  return RigidTransform(R, at);
}

TEST(ClustersTest, LinksPointsWithinTheDistanceOnly) {
  const std::vector<Vector3d> points = {{0, 0, 0}, {0.009, 0, 0}, {0.018, 0, 0}, {0.05, 0, 0}};
  const std::vector<int> c = ConnectedComponents(points, 0.01);
  EXPECT_EQ(c, (std::vector<int>{0, 0, 0, 1}));
}

TEST(HandoverTest, TurnsTheDangerousPartAwayFromTheHumanWhereverTheHumanStands) {
  PointCloud cloud;
  const Vector3d start(0.45, 0, 0.01), axis(1, 0, 0);
  AddTool(start, axis, &cloud);
  HandoverRequest request;
  request.dangerous_channel = "relevancy_1";
  request.workspace_W = kWorkspace;
  request.X_WG = TopDownGrasp(start + 0.05 * axis, axis);
  request.grasp_depth_m = 0.01;
  for (const Vector3d& human : {Vector3d(1.0, 0, 0.3), Vector3d(0.5, 0.6, 0.25),
                                Vector3d(0.5, -0.6, 0.25), Vector3d(0.2, 0.3, 0.2)}) {
    request.human_W = human;
    absl::StatusOr<HandoverPlan> plan = PlanHandover(cloud, request);
    ASSERT_TRUE(plan.ok()) << plan.status();
    // The blade's centroid, 0.1 m along the tool from the held point.
    EXPECT_LT((plan->dangerous_W - (start + 0.15 * axis)).norm(), 1e-3);
    EXPECT_NEAR((plan->handover_W - plan->held_W).z(), request.lift_m, 1e-9);
    // Checked here from the returned turn, not the planner's angle.
    const Vector3d blade = plan->R_turn * (plan->dangerous_W - plan->held_W);
    const double angle = AngleBetween(blade, human - plan->handover_W);
    EXPECT_GT(angle, 150 * M_PI / 180) << human.transpose();
    EXPECT_NEAR(plan->angle_rad, angle, 1e-9);
    EXPECT_TRUE(plan->X_WG.rotation().isApprox(plan->R_turn * request.X_WG.rotation(), 1e-9));
    EXPECT_LE((plan->robot.X_WF.translation() - request.base_W).norm(), request.reach_m);
  }
}

TEST(HandoverTest, TheDangerousPartIsTheHeldToolsHeaviestRegion) {
  // Another tool's longer blade lights up too, 0.3 m away (a prompt that means both), and a few
  // views took the held tool's handle for its dangerous part: the held tool's blade counts.
  PointCloud cloud;
  AddTool({0.45, -0.1, 0.01}, {1, 0, 0}, &cloud);
  std::vector<float>& danger = cloud.channels["relevancy_1"];
  for (size_t i = 0; i < cloud.size(); ++i) {
    const double x = cloud.points[i].x();
    if (x > 0.47 && x < 0.49) danger[i] = 0.8f;  // 2 cm of the handle
  }
  for (double x = 0.45; x <= 0.75; x += 0.002) {
    cloud.points.emplace_back(x, 0.2, 0.01);
    danger.push_back(1.f);
  }
  HandoverRequest request;
  request.dangerous_channel = "relevancy_1";
  request.workspace_W = kWorkspace;
  request.X_WG = TopDownGrasp({0.5, -0.1, 0.01}, {1, 0, 0});
  request.human_W = {1.0, 0, 0.3};
  absl::StatusOr<HandoverPlan> plan = PlanHandover(cloud, request);
  ASSERT_TRUE(plan.ok()) << plan.status();
  EXPECT_LT((plan->dangerous_W - Vector3d(0.6, -0.1, 0.01)).norm(), 1e-3);
}

TEST(HandoverTest, BadInputNamesTheField) {
  PointCloud cloud;
  AddTool({0.45, 0, 0.01}, {1, 0, 0}, &cloud);
  HandoverRequest request;
  request.dangerous_channel = "relevancy_7";
  request.workspace_W = kWorkspace;
  request.X_WG = TopDownGrasp({0.5, 0, 0.01}, {1, 0, 0});
  request.human_W = {1, 0, 0.3};
  absl::StatusOr<HandoverPlan> plan = PlanHandover(cloud, request);
  EXPECT_EQ(plan.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(plan.status().message(), "dangerous_channel")) << plan.status();
  request.dangerous_channel = "relevancy_1";
  request.human_W = {NAN, 0, 0.3};
  plan = PlanHandover(cloud, request);
  EXPECT_EQ(plan.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(plan.status().message(), "human_p_W: (nan, 0, 0.3)"))
      << plan.status();
  request.human_W = request.X_WG.translation() + Vector3d(0, 0, request.lift_m);
  plan = PlanHandover(cloud, request);
  EXPECT_EQ(plan.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(plan.status().message(), "from the handover point"))
      << plan.status();
}

TEST(PickPlaceTest, TheHeldObjectIsThePointsConnectedToTheGrasp) {
  // A 4 cm cylinder, 9 cm tall, at (0.5, 0.1) beside a block; the table's points are left out.
  PointCloud cloud;
  for (int layer = 0; layer <= 30; ++layer) {
    const double z = 0.003 * layer;
    for (int k = 0; k < 90; ++k) {
      const double a = 2 * M_PI * k / 90;
      cloud.points.emplace_back(0.5 + 0.04 * std::cos(a), 0.1 + 0.04 * std::sin(a), z);
    }
  }
  for (double x = 0.6; x <= 0.65; x += 0.003) {
    for (double z = 0; z <= 0.05; z += 0.003) cloud.points.emplace_back(x, 0.1, z);
  }
  for (double x = 0.3; x <= 0.8; x += 0.004) cloud.points.emplace_back(x, -0.1, 0.0);
  absl::StatusOr<HeldObject> held =
      FindHeldObject(cloud, kWorkspace, Plane(), Vector3d(0.5, 0.14, 0.05));
  ASSERT_TRUE(held.ok()) << held.status();
  EXPECT_LT((held->bottom_W - Vector3d(0.5, 0.1, 0)).norm(), 0.002);
  EXPECT_NEAR(held->footprint_radius_m, 0.04, 0.002);
  EXPECT_NEAR(held->height_m, 0.09, 0.003);
  EXPECT_EQ(FindHeldObject(cloud, kWorkspace, Plane(), Vector3d(0.4, -0.2, 0.1)).status().code(),
            absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace p2a::grasp
