// Grasp generation on analytic objects (a box and a cylinder on a table), sampled here with
// their true normals: every grasp is collision-free, within the opening and antipodal by the
// true normals; the result is deterministic; empty results and bad input say why.
#include "server/grasp/grasp_generator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <utility>

#include "server/grasp/grasp_cloud.h"
#include "server/grasp/grasp_test_util.h"

namespace p2a::grasp {
namespace {

using Eigen::Vector3d;
using Eigen::Vector3f;

constexpr double kSpacing = 0.002;  // like the fused cloud's 2 mm voxels

void AddPoint(PointCloud* cloud, const Vector3d& p, const Vector3d& n, float relevancy) {
  cloud->points.push_back(p.cast<float>());
  cloud->normals.push_back(n.cast<float>());
  cloud->channels["relevancy_0"].push_back(relevancy);
}

// The table top around (0.55, 0): a 0.4 m square at z = 0.
void AddTable(PointCloud* cloud) {
  for (double x = 0.35; x <= 0.75; x += kSpacing) {
    for (double y = -0.2; y <= 0.2; y += kSpacing) AddPoint(cloud, {x, y, 0}, {0, 0, 1}, 0);
  }
}

// The five faces a camera above the table sees of the box [lo, hi].
void AddBox(PointCloud* cloud, const Vector3d& lo, const Vector3d& hi, float relevancy) {
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      if (axis == 2 && side == 0) continue;  // the bottom rests on the table
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      for (double a = lo[u]; a <= hi[u] + 1e-9; a += kSpacing) {
        for (double b = lo[v]; b <= hi[v] + 1e-9; b += kSpacing) {
          Vector3d p, n = Vector3d::Zero();
          p[axis] = side ? hi[axis] : lo[axis];
          p[u] = a;
          p[v] = b;
          n[axis] = side ? 1 : -1;
          AddPoint(cloud, p, n, relevancy);
        }
      }
    }
  }
}

// A contact within this of a face touches it: the cloud is down-sampled to 4 mm voxels.
constexpr double kTouch = 0.002;

// The normals of the box's faces that p touches.
std::vector<Vector3d> BoxNormals(const Vector3d& lo, const Vector3d& hi, const Vector3d& p) {
  std::vector<Vector3d> normals;
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      if (std::abs(p[axis] - (side ? hi[axis] : lo[axis])) > kTouch) continue;
      Vector3d n = Vector3d::Zero();
      n[axis] = side ? 1 : -1;
      normals.push_back(n);
    }
  }
  return normals;
}

// A standing cylinder: side and top.
void AddCylinder(PointCloud* cloud, const Eigen::Vector2d& c, double r, double h) {
  const int around = static_cast<int>(2 * M_PI * r / kSpacing);
  for (int k = 0; k < around; ++k) {
    const double a = 2 * M_PI * k / around;
    const Vector3d n(std::cos(a), std::sin(a), 0);
    for (double z = 0; z <= h; z += kSpacing) {
      AddPoint(cloud, Vector3d(c.x(), c.y(), z) + r * n, n, 0);
    }
  }
  for (double x = -r; x <= r; x += kSpacing) {
    for (double y = -r; y <= r; y += kSpacing) {
      if (x * x + y * y < r * r) AddPoint(cloud, {c.x() + x, c.y() + y, h}, {0, 0, 1}, 0);
    }
  }
}

// The normals of the cylinder's side and top where p touches them.
std::vector<Vector3d> CylinderNormals(const Eigen::Vector2d& c, double r, double h,
                                      const Vector3d& p) {
  const Eigen::Vector2d radial = p.head<2>() - c;
  std::vector<Vector3d> normals;
  if (std::abs(radial.norm() - r) <= kTouch) normals.emplace_back(radial.x(), radial.y(), 0);
  if (std::abs(p.z() - h) <= kTouch) normals.push_back(Vector3d::UnitZ());
  for (Vector3d& n : normals) n.normalize();
  return normals;
}

GraspRequest Request(const std::string& channel = "") {
  GraspRequest request;
  request.relevancy_channel = channel;
  request.workspace_W = Eigen::AlignedBox3d(Vector3d(0.3, -0.25, 0), Vector3d(0.8, 0.25, 0.3));
  // A ring of cameras around the objects and one above, as a scan's views.
  for (int k = 0; k < 8; ++k) {
    const double a = k * M_PI / 4;
    request.viewpoints_W.emplace_back(0.55 + 0.4 * std::cos(a), 0.4 * std::sin(a), 0.35);
  }
  request.viewpoints_W.emplace_back(0.55, 0, 0.6);
  return request;
}

GraspOptions AllGrasps() {
  GraspOptions options;
  options.max_grasps = 0;
  return options;
}

const Vector3d kBoxLo(0.525, -0.015, 0), kBoxHi(0.575, 0.015, 0.06);
// A second, smaller box beside it: the relevant one in the selection tests.
const Vector3d kRelevantLo(0.42, 0.08, 0), kRelevantHi(0.46, 0.11, 0.05);
const Eigen::AlignedBox3d kRelevantBox(kRelevantLo, kRelevantHi);

// The table, the box at `box_relevancy` and the relevant box at `relevant_relevancy`
// (channel "relevancy_0").
PointCloud TwoBoxes(float box_relevancy, float relevant_relevancy) {
  PointCloud cloud;
  AddTable(&cloud);
  AddBox(&cloud, kBoxLo, kBoxHi, box_relevancy);
  AddBox(&cloud, kRelevantLo, kRelevantHi, relevant_relevancy);
  return cloud;
}

TEST(GraspGeneratorTest, BoxGraspsAreCollisionFreeWithinTheOpeningAndAntipodal) {
  PointCloud cloud;
  AddTable(&cloud);
  AddBox(&cloud, kBoxLo, kBoxHi, 0);
  const GraspOptions options = AllGrasps();
  absl::StatusOr<GraspResult> result = GenerateGrasps(cloud, Request(), options);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_GE(result->grasps.size(), 5u) << result->empty_reason;
  for (const Grasp& g : result->grasps) {
    EXPECT_TRUE(testing::IsCollisionFree(g, cloud, options, Plane(), options.voxel_size_m / 2));
    EXPECT_TRUE(testing::IsAntipodal(
        g, [](const Vector3d& p) { return BoxNormals(kBoxLo, kBoxHi, p); }, options));
    // It closes on the box: at least its thinnest side, at most the opening.
    EXPECT_GE(g.width_m, 0.03 - 0.004);
    EXPECT_LE(g.width_m, options.gripper.max_opening_m);
    EXPECT_TRUE(Eigen::AlignedBox3d(kBoxLo, kBoxHi).contains(g.X_WG.translation()));
    EXPECT_GT(g.quality, 0);
    EXPECT_LE(g.quality, 1);
  }
  // The list is ranked by quality without a relevancy channel.
  for (size_t i = 1; i < result->grasps.size(); ++i) {
    EXPECT_GE(result->grasps[i - 1].quality, result->grasps[i].quality);
  }
}

TEST(GraspGeneratorTest, CylinderGraspsAreCollisionFreeWithinTheOpeningAndAntipodal) {
  const Eigen::Vector2d c(0.55, 0.05);
  const double r = 0.025, h = 0.1;
  PointCloud cloud;
  AddTable(&cloud);
  AddCylinder(&cloud, c, r, h);
  const GraspOptions options = AllGrasps();
  absl::StatusOr<GraspResult> result = GenerateGrasps(cloud, Request(), options);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_GE(result->grasps.size(), 5u) << result->empty_reason;
  for (const Grasp& g : result->grasps) {
    EXPECT_TRUE(testing::IsCollisionFree(g, cloud, options, Plane(), options.voxel_size_m / 2));
    EXPECT_TRUE(testing::IsAntipodal(
        g, [&](const Vector3d& p) { return CylinderNormals(c, r, h, p); }, options));
    EXPECT_GE(g.width_m, 2 * r - 0.004);
    EXPECT_LE(g.width_m, options.gripper.max_opening_m);
  }
}

TEST(GraspGeneratorTest, WithoutNormalsEachPointsCameraOrientsThem) {
  PointCloud cloud;
  AddTable(&cloud);
  AddBox(&cloud, kBoxLo, kBoxHi, 0);
  // As unprojected views give it: no normals, each point tagged with the camera that saw it
  // (one in front of its face).
  const GraspRequest request = Request();
  std::vector<float>& views = cloud.channels[kViewChannel];
  for (size_t i = 0; i < cloud.size(); ++i) {
    int best = 0;
    for (size_t v = 0; v < request.viewpoints_W.size(); ++v) {
      const Vector3d to = request.viewpoints_W[v] - cloud.points[i].cast<double>();
      const Vector3d to_best = request.viewpoints_W[best] - cloud.points[i].cast<double>();
      if (to.normalized().dot(cloud.normals[i].cast<double>()) >
          to_best.normalized().dot(cloud.normals[i].cast<double>())) {
        best = static_cast<int>(v);
      }
    }
    views.push_back(static_cast<float>(best));
  }
  cloud.normals.clear();
  const GraspOptions options = AllGrasps();
  absl::StatusOr<GraspResult> result = GenerateGrasps(cloud, request, options);
  ASSERT_TRUE(result.ok()) << result.status();
  // Normals flipped into the box would fail every friction-cone test.
  ASSERT_GE(result->grasps.size(), 5u) << result->empty_reason;
  for (const Grasp& g : result->grasps) {
    EXPECT_TRUE(testing::IsAntipodal(
        g, [](const Vector3d& p) { return BoxNormals(kBoxLo, kBoxHi, p); }, options));
  }
  cloud.channels.erase(kViewChannel);
  const absl::Status blind = GenerateGrasps(cloud, request, options).status();
  EXPECT_EQ(blind.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(blind.message().find("\"view\" channel"), std::string::npos) << blind;
}

TEST(GraspGeneratorTest, DeterministicForASeedWhateverTheThreads) {
  PointCloud cloud;
  AddTable(&cloud);
  AddBox(&cloud, kBoxLo, kBoxHi, 0);
  AddCylinder(&cloud, {0.45, 0.1}, 0.02, 0.08);
  GraspOptions options = AllGrasps();
  options.seed = 7;
  options.threads = 1;
  absl::StatusOr<GraspResult> a = GenerateGrasps(cloud, Request(), options);
  options.threads = 2;
  absl::StatusOr<GraspResult> b = GenerateGrasps(cloud, Request(), options);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_GT(a->grasps.size(), 0u);
  ASSERT_EQ(a->grasps.size(), b->grasps.size());
  for (size_t i = 0; i < a->grasps.size(); ++i) {
    EXPECT_EQ(ToGraspnetArray(a->grasps[i]), ToGraspnetArray(b->grasps[i])) << i;
  }
}

// TwoBoxes with a spike of 1.0 on the box: a few millimetres of its +y face, halfway along and
// up, near every grasp across it (a fused field's voxel seen by one view at its mask's peak).
PointCloud SpikedBoxes(float box_relevancy, float relevant_relevancy) {
  PointCloud cloud = TwoBoxes(box_relevancy, relevant_relevancy);
  std::vector<float>& relevancy = cloud.channels["relevancy_0"];
  int spike_points = 0;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Vector3f& p = cloud.points[i];
    if (std::abs(p.x() - 0.55f) < 0.003f && p.y() > 0.0149f && std::abs(p.z() - 0.03f) < 0.003f) {
      relevancy[i] = 1.f;
      ++spike_points;
    }
  }
  EXPECT_GT(spike_points, 0);
  return cloud;
}

// A fused field is spiky: one voxel at a view's mask peak. Grasps rank by the relevancy
// averaged over a centimetre, so a box relevant all over beats a box with one relevant spot.
TEST(GraspGeneratorTest, AnObjectRelevantAllOverOutranksARelevantSpike) {
  const PointCloud cloud = SpikedBoxes(0, 0.5f);
  absl::StatusOr<GraspResult> result = GenerateGrasps(cloud, Request("relevancy_0"), AllGrasps());
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->grasps.empty()) << result->empty_reason;
  const Grasp& best = result->grasps.front();
  EXPECT_TRUE(kRelevantBox.contains(best.X_WG.translation()))
      << best.X_WG.translation().transpose();
  EXPECT_NEAR(best.relevancy, 0.5, 1e-6);  // the raw value, as the paper reads it
  EXPECT_NEAR(best.smoothed_relevancy, 0.5, 0.05);
}

// The field's answer is the point the views agree on; its relevancy may be lower than a
// neighbour's (a cup's grasps at 0.08 below a mug handle's 0.12 while the answer lay on the cup).
// Grasps that hold it between the fingers rank first, whatever their relevancy.
TEST(GraspGeneratorTest, GraspsHoldingTheAnswerRankFirst) {
  const PointCloud cloud = TwoBoxes(0.02f, 0.5f);
  GraspRequest request = Request("relevancy_0");
  request.answer_W = Vector3d(0.55, kBoxHi.y(), 0.03);  // on the low box's +y face
  absl::StatusOr<GraspResult> result = GenerateGrasps(cloud, request, AllGrasps());
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->grasps.empty()) << result->empty_reason;
  const Grasp& best = result->grasps.front();
  ASSERT_TRUE(best.holds_answer);
  EXPECT_TRUE(Eigen::AlignedBox3d(kBoxLo, kBoxHi).contains(best.X_WG.translation()))
      << best.X_WG.translation().transpose();
  EXPECT_NEAR(best.relevancy, 0.02, 1e-6);
  // The answer lies between the fingers: across the closing direction within the width, and
  // beside the fingers' contact centre.
  const Vector3d a_G = best.X_WG.inverse() * *request.answer_W;
  EXPECT_LE(std::abs(a_G.y()), best.width_m / 2 + 0.005) << a_G.transpose();
  EXPECT_LE(std::abs(a_G.z()), AllGrasps().gripper.finger_height_m / 2 + 0.005) << a_G.transpose();
  // The holding grasps of at least a tenth of the best quality precede every other, and the
  // others still rank the relevant box first.
  double best_quality = 0;
  for (const Grasp& g : result->grasps) best_quality = std::max(best_quality, g.quality);
  auto promoted = [&](const Grasp& g) { return g.holds_answer && g.quality >= 0.1 * best_quality; };
  size_t first = 0;
  while (first < result->grasps.size() && promoted(result->grasps[first])) ++first;
  ASSERT_LT(first, result->grasps.size());
  for (size_t i = first; i < result->grasps.size(); ++i) {
    ASSERT_FALSE(promoted(result->grasps[i])) << i;
  }
  EXPECT_TRUE(kRelevantBox.contains(result->grasps[first].X_WG.translation()));
  // Demanding the best quality of a holder: the relevant box first again, unless the best grasp
  // of all holds the answer.
  GraspOptions demanding = AllGrasps();
  demanding.answer_min_quality_fraction = 1;
  result = GenerateGrasps(cloud, request, demanding);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->grasps.empty());
  if (!result->grasps.front().holds_answer) {
    EXPECT_TRUE(kRelevantBox.contains(result->grasps.front().X_WG.translation()));
  } else {
    EXPECT_DOUBLE_EQ(result->grasps.front().quality, best_quality);
  }
  // An answer nothing holds (in the air above the boxes) changes nothing.
  request.answer_W = Vector3d(0.5, 0, 0.25);
  result = GenerateGrasps(cloud, request, AllGrasps());
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->grasps.empty());
  for (const Grasp& g : result->grasps) ASSERT_FALSE(g.holds_answer);
  EXPECT_TRUE(kRelevantBox.contains(result->grasps.front().X_WG.translation()));
}

// Whether `grasps` are ordered by key (higher first), ties by quality.
template <typename Key>
::testing::AssertionResult RankedBy(const std::vector<Grasp>& grasps, Key key) {
  for (size_t i = 1; i < grasps.size(); ++i) {
    const double a = key(grasps[i - 1]), b = key(grasps[i]);
    if (a < b || (a == b && grasps[i - 1].quality < grasps[i].quality)) {
      return ::testing::AssertionFailure()
             << "grasp " << i << " (" << b << ", quality " << grasps[i].quality
             << ") outranks grasp " << i - 1 << " (" << a << ", " << grasps[i - 1].quality << ")";
    }
  }
  return ::testing::AssertionSuccess();
}

GraspOptions PaperRanking() {
  GraspOptions options = AllGrasps();
  options.rank_by_smoothed_relevancy = false;
  options.rank_by_closing_region = false;
  options.relevancy_tiers = false;
  return options;
}

// The paper's ranking: the highest raw relevancy of the 30 cloud points nearest the contact
// centre, ties by quality. The spike on the box (raw 0.35 in its voxel) outranks the relevant box
// (0.2 all over) that the smoothed ranking puts first.
TEST(GraspGeneratorTest, ThePapersRankingIsTheRawRelevancyOfTheNearestPoints) {
  const PointCloud cloud = SpikedBoxes(0.02f, 0.2f);
  const GraspRequest request = Request("relevancy_0");
  const GraspOptions options = PaperRanking();
  ASSERT_EQ(options.selection_k, 30);
  absl::StatusOr<GraspResult> result = GenerateGrasps(cloud, request, options);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->grasps.empty()) << result->empty_reason;
  EXPECT_TRUE(RankedBy(result->grasps, [](const Grasp& g) { return g.relevancy; }));
  EXPECT_TRUE(Eigen::AlignedBox3d(kBoxLo, kBoxHi).contains(result->grasps[0].X_WG.translation()));
  EXPECT_GT(result->grasps[0].relevancy, 0.3);
  // Each grasp's relevancy, by brute force over the generator's cloud.
  absl::StatusOr<GraspCloud> grasp_cloud = GraspCloud::Build(cloud, request, options);
  ASSERT_TRUE(grasp_cloud.ok()) << grasp_cloud.status();
  for (const Grasp& g : result->grasps) {
    std::vector<std::pair<float, float>> by_distance;  // (distance, relevancy)
    for (size_t i = 0; i < grasp_cloud->size(); ++i) {
      by_distance.emplace_back(
          (grasp_cloud->points()[i] - g.X_WG.translation().cast<float>()).norm(),
          grasp_cloud->relevancy()[i]);
    }
    std::sort(by_distance.begin(), by_distance.end());
    float highest = 0;
    for (int k = 0; k < 30; ++k) highest = std::max(highest, by_distance[k].second);
    EXPECT_FLOAT_EQ(g.relevancy, highest);
  }
  const absl::StatusOr<GraspResult> smoothed = GenerateGrasps(cloud, request, AllGrasps());
  ASSERT_TRUE(smoothed.ok() && !smoothed->grasps.empty());
  EXPECT_TRUE(kRelevantBox.contains(smoothed->grasps[0].X_WG.translation()));
}

// The grasps as a set: the same hands with the same quality, whatever their order.
std::vector<std::array<float, 17>> Unordered(const std::vector<Grasp>& grasps) {
  std::vector<std::array<float, 17>> rows;
  for (const Grasp& g : grasps) rows.push_back(ToGraspnetArray(g));
  std::sort(rows.begin(), rows.end());
  return rows;
}

// From the paper's ranking, each of the server's departures alone reorders the same grasps (the
// search and the quality stay) by its own rule.
TEST(GraspGeneratorTest, EachRankingSwitchAloneReordersTheSameGrasps) {
  const PointCloud cloud = SpikedBoxes(0.02f, 0.2f);
  GraspRequest request = Request("relevancy_0");
  absl::StatusOr<GraspResult> paper = GenerateGrasps(cloud, request, PaperRanking());
  ASSERT_TRUE(paper.ok()) << paper.status();
  ASSERT_GT(paper->grasps.size(), 5u) << paper->empty_reason;
  auto order_differs = [&](const std::vector<Grasp>& grasps) {
    for (size_t i = 0; i < grasps.size(); ++i) {
      if (!grasps[i].X_WG.translation().isApprox(paper->grasps[i].X_WG.translation())) return true;
    }
    return false;
  };
  auto raw = [](const Grasp& g) { return g.relevancy; };

  GraspOptions options = PaperRanking();
  options.rank_by_smoothed_relevancy = true;
  absl::StatusOr<GraspResult> result = GenerateGrasps(cloud, request, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(Unordered(result->grasps), Unordered(paper->grasps));
  EXPECT_TRUE(RankedBy(result->grasps, [](const Grasp& g) { return g.smoothed_relevancy; }));
  EXPECT_TRUE(order_differs(result->grasps));

  // By what the fingers hold: each grasp's closing relevancy is the mean raw relevancy of the
  // generator's cloud points between its closed fingers.
  options = PaperRanking();
  options.rank_by_closing_region = true;
  result = GenerateGrasps(cloud, request, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(Unordered(result->grasps), Unordered(paper->grasps));
  EXPECT_TRUE(RankedBy(result->grasps, [](const Grasp& g) { return g.closing_relevancy; }));
  EXPECT_TRUE(order_differs(result->grasps));
  absl::StatusOr<GraspCloud> grasp_cloud = GraspCloud::Build(cloud, request, options);
  ASSERT_TRUE(grasp_cloud.ok()) << grasp_cloud.status();
  for (const Grasp& g : result->grasps) {
    double sum = 0;
    int held = 0;
    for (size_t i = 0; i < grasp_cloud->size(); ++i) {
      const Vector3d p_G = g.X_WG.inverse() * grasp_cloud->points()[i].cast<double>();
      const double tol = options.voxel_size_m / 2;
      if (std::abs(p_G.y()) <= g.width_m / 2 + tol &&
          std::abs(p_G.z()) <= options.gripper.finger_height_m / 2 + tol &&
          p_G.x() <= g.depth_m + tol &&
          p_G.x() >= g.depth_m - options.gripper.finger_length_m - tol) {
        sum += grasp_cloud->relevancy()[i];
        ++held;
      }
    }
    ASSERT_GT(held, 0);
    EXPECT_NEAR(g.closing_relevancy, sum / held, 1e-6);
  }

  options = PaperRanking();
  options.relevancy_tiers = true;
  result = GenerateGrasps(cloud, request, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(Unordered(result->grasps), Unordered(paper->grasps));
  const double top = paper->grasps[0].relevancy, tie = options.relevancy_tie_fraction * top;
  EXPECT_TRUE(RankedBy(result->grasps,
                       [&](const Grasp& g) { return -std::floor((top - g.relevancy) / tie); }));
  EXPECT_TRUE(order_differs(result->grasps));

  // The answer on the relevant box: its holders (of a tenth of the best quality) first, then the
  // paper's order.
  request.answer_W = Vector3d(0.44, kRelevantHi.y(), 0.025);
  result = GenerateGrasps(cloud, request, PaperRanking());
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(Unordered(result->grasps), Unordered(paper->grasps));
  double best_quality = 0;
  for (const Grasp& g : result->grasps) best_quality = std::max(best_quality, g.quality);
  size_t holders = 0;
  while (holders < result->grasps.size() && result->grasps[holders].holds_answer &&
         result->grasps[holders].quality >= 0.1 * best_quality) {
    ++holders;
  }
  ASSERT_GT(holders, 0u);
  const std::vector<Grasp> first(result->grasps.begin(), result->grasps.begin() + holders);
  const std::vector<Grasp> rest(result->grasps.begin() + holders, result->grasps.end());
  EXPECT_TRUE(RankedBy(first, raw));
  EXPECT_TRUE(RankedBy(rest, raw));
  EXPECT_TRUE(order_differs(result->grasps));
}

TEST(GraspGeneratorTest, RelevancySeedsAndSelectsTheRelevantObject) {
  const PointCloud cloud = TwoBoxes(0, 1.f);
  GraspOptions options = AllGrasps();
  absl::StatusOr<GraspResult> result = GenerateGrasps(cloud, Request("relevancy_0"), options);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->grasps.empty()) << result->empty_reason;
  EXPECT_TRUE(kRelevantBox.contains(result->grasps.front().X_WG.translation()));
  EXPECT_FLOAT_EQ(result->grasps.front().relevancy, 1.f);
  // Seeds only in the relevant region: every grasp is on it.
  options.num_seeds = 0;
  result = GenerateGrasps(cloud, Request("relevancy_0"), options);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->grasps.empty()) << result->empty_reason;
  // Down-sampled points lie up to kTouch off the faces: a centre that near is on the box.
  Eigen::AlignedBox3d near_relevant = kRelevantBox;
  near_relevant.extend(kRelevantLo - Vector3d::Constant(kTouch))
      .extend(kRelevantHi + Vector3d::Constant(kTouch));
  for (const Grasp& g : result->grasps) {
    EXPECT_TRUE(near_relevant.contains(g.X_WG.translation())) << g.X_WG.translation().transpose();
  }
}

TEST(GraspGeneratorTest, NothingGraspableCarriesTheReason) {
  PointCloud table;
  AddTable(&table);
  absl::StatusOr<GraspResult> result = GenerateGrasps(table, Request(), {});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->grasps.empty());
  EXPECT_NE(result->empty_reason.find("no cloud points above the table"), std::string::npos)
      << result->empty_reason;

  PointCloud crate = table;  // 0.2 m wide: wider than the hand opens in every direction
  AddBox(&crate, {0.45, -0.1, 0}, {0.65, 0.1, 0.1}, 0);
  result = GenerateGrasps(crate, Request(), {});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->grasps.empty());
  EXPECT_NE(result->empty_reason.find("no hand fits"), std::string::npos) << result->empty_reason;
  EXPECT_NE(result->empty_reason.find("finger collision"), std::string::npos);
}

TEST(GraspGeneratorTest, BadInputNamesTheField) {
  PointCloud cloud;
  AddTable(&cloud);
  absl::StatusOr<GraspResult> result = GenerateGrasps(cloud, Request("relevancy_9"), {});
  EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(result.status().message().find("relevancy_9"), std::string::npos);
  GraspOptions options;
  options.voxel_size_m = 0;
  result = GenerateGrasps(cloud, Request(), options);
  EXPECT_NE(result.status().message().find("options.voxel_size_m"), std::string::npos);
  // An uncertainty as wide as the widest cone would reject every contact.
  options = {};
  options.normal_uncertainty_rad = std::atan(options.friction_coefficients.back());
  result = GenerateGrasps(cloud, Request(), options);
  EXPECT_NE(result.status().message().find("options.normal_uncertainty_rad"), std::string::npos);
  options = {};
  options.relevancy_tie_fraction = 1.5;
  result = GenerateGrasps(cloud, Request(), options);
  EXPECT_NE(result.status().message().find("options.relevancy_tie_fraction"), std::string::npos);
  options = {};
  options.answer_tolerance_m = -0.001;
  result = GenerateGrasps(cloud, Request(), options);
  EXPECT_NE(result.status().message().find("options.answer_tolerance_m"), std::string::npos);
  options = {};
  options.answer_min_quality_fraction = 1.5;
  result = GenerateGrasps(cloud, Request(), options);
  EXPECT_NE(result.status().message().find("options.answer_min_quality_fraction"),
            std::string::npos);
  GraspRequest no_answer = Request();
  no_answer.answer_W = Vector3d(0.5, std::nan(""), 0);
  result = GenerateGrasps(cloud, no_answer, {});
  EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(result.status().message().find("request.answer_W"), std::string::npos);
  GraspRequest no_workspace = Request();
  no_workspace.workspace_W = Eigen::AlignedBox3d();
  EXPECT_NE(GenerateGrasps(cloud, no_workspace, {}).status().message().find("workspace_W"),
            std::string::npos);
}

}  // namespace
}  // namespace p2a::grasp
