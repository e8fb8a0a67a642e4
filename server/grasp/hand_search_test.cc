// The hand search's stages, one reject reason at a time: for each, a small input that passes
// every earlier stage and is rejected by that one, counted exactly. The hand approaches straight
// down onto a seed 20 cm above the table and closes along y; thin sheets of points stand in for
// objects.
#include <gtest/gtest.h>

#include <numeric>
#include <ostream>
#include <string>

#include "absl/strings/str_format.h"
#include "common/geometry/grasp_execution.h"
#include "server/grasp/hand_search_stages.h"

namespace p2a::grasp::hand_search {

// Test output names the reason.
void PrintTo(Reject reject, std::ostream* os) {
  constexpr const char* kNames[] = {"kFingerCollision", "kEmpty",    "kTooWide",
                                    "kTooNarrow",       "kTable",    "kPalmOrCorridor",
                                    "kNotAntipodal",    "kUnstable", "kOffPads"};
  *os << kNames[static_cast<int>(reject)];
}

namespace {

using Eigen::Vector3d;

constexpr double kSeedZ = 0.2;
const Eigen::Vector3f kSeed(0, 0, kSeedZ);

// The Franka hand's default search (10 fingertip depths, 0.05 m to 0.005 m past the seed) at
// one orientation.
GraspOptions Options() {
  GraspOptions options;
  options.threads = 1;
  return options;
}

// Only the two deepest fingertip depths (0.05 and 0.045 m), where an object reaching 6 cm below
// the seed fills the pads and stays clear of the palm.
GraspOptions DeepOptions() {
  GraspOptions options = Options();
  options.min_fingertip_depth_m = 0.045;
  return options;
}

// Approach along -z, close along y; the fingers' height is along x. Hand coordinates: x is the
// depth below the seed, y is world y.
HandFrame DownFrame() { return {LocalFrame{{0, 0, 1}, {1, 0, 0}, {0, 1, 0}}, true}; }

HandPose PoseOver(const Eigen::Vector3f& seed_W, const GraspOptions& options) {
  return PoseAt(DownFrame(), 0, seed_W, Plane::Horizontal(0), options);
}

// A band point at hand coordinates (x, y); the pose's theta is 0, so they are also its slice's.
BandPoint At(double x, double y) { return {static_cast<float>(x), static_cast<float>(y), 0, 0}; }

// Points along x in [0, 0.06) at each of `ys`, 1 mm apart.
std::vector<BandPoint> Strips(const std::vector<double>& ys) {
  std::vector<BandPoint> band;
  for (double y : ys) {
    for (double x = 0.0005; x < 0.06; x += 0.001) band.push_back(At(x, y));
  }
  return band;
}

// Points on the axis-aligned rectangle from lo to hi (flat along one axis), 1 mm apart and
// half a millimetre in from its edges, so that none lies on a voxel boundary.
void AddRect(PointCloud* cloud, const Vector3d& lo, const Vector3d& hi, const Vector3d& normal) {
  int flat = 0;
  while (lo[flat] != hi[flat]) ++flat;
  const int u = (flat + 1) % 3, v = (flat + 2) % 3;
  for (double a = lo[u] + 0.0005; a < hi[u]; a += 0.001) {
    for (double b = lo[v] + 0.0005; b < hi[v]; b += 0.001) {
      Vector3d p = lo;
      p[u] = a;
      p[v] = b;
      cloud->points.push_back(p.cast<float>());
      cloud->normals.push_back(normal.cast<float>());
    }
  }
}

// A sheet facing y at world y, from the seed down to 6 cm below it, over world x in [x0, x1].
void AddSheetAcrossY(PointCloud* cloud, double y, double x0 = -0.01, double x1 = 0.01) {
  AddRect(cloud, {x0, y, kSeedZ - 0.06}, {x1, y, kSeedZ}, {0, y < 0 ? -1.0 : 1.0, 0});
}

GraspCloud Build(const PointCloud& cloud_W, const GraspOptions& options) {
  GraspRequest request;
  request.workspace_W = Eigen::AlignedBox3d(Vector3d(-0.2, -0.2, 0), Vector3d(0.2, 0.2, 0.4));
  absl::StatusOr<GraspCloud> cloud = GraspCloud::Build(cloud_W, request, options);
  EXPECT_TRUE(cloud.ok()) << cloud.status();
  return *std::move(cloud);
}

// The cloud's band around the seed.
std::vector<BandPoint> BandOf(const GraspCloud& cloud, const GraspOptions& options) {
  std::vector<int> all(cloud.size());
  std::iota(all.begin(), all.end(), 0);
  return BandAround(cloud, all, kSeed, DownFrame().frame, options);
}

// A cloud for the searches on made-up bands, which never look at it.
const GraspCloud& AnyCloud() {
  static const GraspCloud* cloud = [] {
    PointCloud sheets;
    AddSheetAcrossY(&sheets, -0.015);
    AddSheetAcrossY(&sheets, 0.015);
    return new GraspCloud(Build(sheets, Options()));
  }();
  return *cloud;
}

std::string Describe(const RejectCounts& r) {
  return absl::StrFormat(
      "finger_collision %d, empty %d, too_wide %d, too_narrow %d, table %d, palm_or_corridor %d, "
      "not_antipodal %d, unstable %d, off_pads %d",
      r.finger_collision, r.empty, r.too_wide, r.too_narrow, r.table, r.palm_or_corridor,
      r.not_antipodal, r.unstable, r.off_pads);
}

// `counts` holds `n` of each reason in `expected` and nothing else.
::testing::AssertionResult CountsAre(const RejectCounts& counts,
                                     const std::vector<std::pair<Reject, int64_t>>& expected) {
  RejectCounts want;
  for (const auto& [reason, n] : expected) CountOf(reason, &want) = n;
  if (Describe(counts) == Describe(want)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "got " << Describe(counts) << "\n want " << Describe(want);
}

struct Search {
  std::optional<Grasp> grasp;
  RejectCounts rejects;
  int64_t hands = 0;
};

Search SearchAll(const GraspCloud& cloud, const Eigen::Vector3f& seed_W,
                 const std::vector<BandPoint>& band, const GraspOptions& options) {
  Search search;
  search.grasp = SearchDepths(cloud, PoseOver(seed_W, options), band, options.gripper.max_opening_m,
                              options, &search.rejects, &search.hands);
  return search;
}

// Finger placements per fingertip depth: -16..16 cells of 2.5 mm.
constexpr int kPlacements = 33;

TEST(HandSearchStagesTest, EachReasonCountsInItsOwnField) {
  const Reject all[] = {Reject::kFingerCollision, Reject::kEmpty,    Reject::kTooWide,
                        Reject::kTooNarrow,       Reject::kTable,    Reject::kPalmOrCorridor,
                        Reject::kNotAntipodal,    Reject::kUnstable, Reject::kOffPads};
  RejectCounts counts;
  for (int i = 0; i < 9; ++i) CountOf(all[i], &counts) += i + 1;
  EXPECT_EQ(Describe(counts),
            "finger_collision 1, empty 2, too_wide 3, too_narrow 4, table 5, palm_or_corridor 6, "
            "not_antipodal 7, unstable 8, off_pads 9");
}

TEST(HandSearchStagesTest, TwoFacingSheetsGiveAGraspAtTheDeepestDepth) {
  const GraspOptions options = DeepOptions();
  PointCloud sheets;
  AddSheetAcrossY(&sheets, -0.015);
  AddSheetAcrossY(&sheets, 0.015);
  const GraspCloud cloud = Build(sheets, options);
  const Search search = SearchAll(cloud, kSeed, BandOf(cloud, options), options);
  ASSERT_TRUE(search.grasp.has_value()) << Describe(search.rejects);
  EXPECT_TRUE(CountsAre(search.rejects, {}));
  EXPECT_EQ(search.hands, kPlacements);
  EXPECT_NEAR(search.grasp->width_m, 0.03, 1e-6);
  EXPECT_NEAR(search.grasp->depth_m, 0.025, 0.003);  // tip - the points' mean depth
  EXPECT_EQ(search.grasp->friction_mu, options.friction_coefficients.front());
}

TEST(HandSearchStagesTest, FingerCollisionWhenEveryPlacementHitsAPoint) {
  // A wall across the whole closing range, 3 mm below the seed: in a finger at every depth.
  std::vector<BandPoint> wall;
  for (double y = -0.1; y <= 0.1; y += 0.001) wall.push_back(At(0.003, y));
  const Search search = SearchAll(AnyCloud(), kSeed, wall, Options());
  EXPECT_FALSE(search.grasp.has_value());
  EXPECT_TRUE(CountsAre(search.rejects, {{Reject::kFingerCollision, 10}}));
  EXPECT_EQ(search.hands, 10 * kPlacements);
}

TEST(HandSearchStagesTest, EmptyWhenNothingLiesBetweenTheFingers) {
  const GraspOptions options = Options();
  const Search search = SearchAll(AnyCloud(), kSeed, {}, options);
  EXPECT_FALSE(search.grasp.has_value());
  EXPECT_TRUE(CountsAre(search.rejects, {{Reject::kEmpty, 10}}));
  EXPECT_EQ(search.hands, 10 * kPlacements);

  FingerRun run;
  int64_t hands = 0;
  const HandSlice slice = SliceFor({}, PoseOver(kSeed, options), options);
  EXPECT_EQ(PlaceFingers(slice.grid, 0.03, options.gripper.max_opening_m, options, &run, &hands),
            Reject::kEmpty);
  EXPECT_EQ(hands, kPlacements);
}

TEST(HandSearchStagesTest, EmptyWhenThePointsLieJustPastTheFingertips) {
  // Half a millimetre deeper than the fingertips: in the grid's cell at the tips, so the
  // placement passes, but not between the fingers.
  const GraspOptions options = Options();
  const double tip = 0.03;
  const std::vector<BandPoint> band = {At(tip + 0.0005, 0), At(tip + 0.0005, 0.01)};
  const HandSlice slice = SliceFor(band, PoseOver(kSeed, options), options);
  FingerRun run;
  int64_t hands = 0;
  ASSERT_EQ(PlaceFingers(slice.grid, tip, options.gripper.max_opening_m, options, &run, &hands),
            std::nullopt);
  InnerSpan span;
  EXPECT_EQ(MeasureInnerSpan(band, slice, tip, run, options, &span), Reject::kEmpty);
  // A millimetre shallower they are held.
  const std::vector<BandPoint> held = {At(tip - 0.0005, -0.005), At(tip - 0.0005, 0.005)};
  const HandSlice held_slice = SliceFor(held, PoseOver(kSeed, options), options);
  EXPECT_EQ(MeasureInnerSpan(held, held_slice, tip, run, options, &span), std::nullopt);
  EXPECT_NEAR(span.width, 0.01, 1e-6);
}

TEST(HandSearchStagesTest, TooNarrowBelowTheGrippersMinimumWidth) {
  const GraspOptions options = Options();
  ASSERT_EQ(options.gripper.min_width_m, 0.002);
  const Search search = SearchAll(AnyCloud(), kSeed, Strips({0.0002, 0.0012}), options);
  EXPECT_FALSE(search.grasp.has_value());
  EXPECT_TRUE(CountsAre(search.rejects, {{Reject::kTooNarrow, 10}}));
  EXPECT_EQ(search.hands, 10 * kPlacements);
}

TEST(HandSearchStagesTest, TooWideWhenNoFreePlacementIsCentredOnTheObject) {
  // An object over y in [6, 29] mm and, 3 cm beyond it, a wall the +y finger hits at every
  // placement right of 2.5 mm: the free placements end short of the object's centre.
  std::vector<double> ys;
  for (double y = 0.006; y < 0.0295; y += 0.001) ys.push_back(y);
  for (double y = 0.0595; y < 0.1; y += 0.001) ys.push_back(y);
  const Search search = SearchAll(AnyCloud(), kSeed, Strips(ys), Options());
  EXPECT_FALSE(search.grasp.has_value());
  EXPECT_TRUE(CountsAre(search.rejects, {{Reject::kTooWide, 10}}));
  EXPECT_EQ(search.hands, 10 * kPlacements);
}

TEST(HandSearchStagesTest, TooWideBeyondTheOpeningLessTheMargins) {
  const GraspOptions options = Options();
  const double tip = 0.03;
  const double w = options.gripper.max_opening_m, m = options.collision_margin_m;
  const FingerRun run{-1, 1, w};
  // 0.5 mm wider than the opening less both margins, still inside the fingers.
  const std::vector<BandPoint> band = {At(0.02, -(w / 2 - m) - 0.00025),
                                       At(0.02, w / 2 - m + 0.00025)};
  const HandSlice slice = SliceFor(band, PoseOver(kSeed, options), options);
  InnerSpan span;
  EXPECT_EQ(MeasureInnerSpan(band, slice, tip, run, options, &span), Reject::kTooWide);
  EXPECT_NEAR(span.width, w - 2 * m + 0.0005, 1e-6);
}

// A hand opened less than fully holds only what leaves kOpenMarginM of the opening for pose
// errors: a 16 mm object fits a 2.5 cm opening's margins but not that.
TEST(HandSearchStagesTest, TooWideForANarrowOpeningWithoutTheAgentsMargin) {
  const GraspOptions options = Options();
  const double tip = 0.03, opening = 0.025;
  const FingerRun run{-1, 1, opening};
  for (const double width : {0.016, 0.014}) {
    const std::vector<BandPoint> band = {At(0.02, -width / 2), At(0.02, width / 2)};
    const HandSlice slice = SliceFor(band, PoseOver(kSeed, options), options);
    InnerSpan span;
    const std::optional<Reject> reject = MeasureInnerSpan(band, slice, tip, run, options, &span);
    EXPECT_NEAR(span.width, width, 1e-6);
    EXPECT_EQ(reject,
              width + kOpenMarginM > opening ? std::optional(Reject::kTooWide) : std::nullopt)
        << width;
  }
}

TEST(HandSearchStagesTest, TableWhenNoDepthKeepsTheFingersAboveIt) {
  // The seed 5 mm above the table: the fingertips even at the shallowest depth reach it.
  const Eigen::Vector3f low(0, 0, 0.005f);
  const GraspOptions options = Options();
  EXPECT_EQ(CheckApproach(PoseOver(low, options), DepthsFor(false, options), options),
            Reject::kTable);
  const Search search = SearchAll(AnyCloud(), low, Strips({-0.015, 0.015}), options);
  EXPECT_FALSE(search.grasp.has_value());
  EXPECT_TRUE(CountsAre(search.rejects, {{Reject::kTable, 10}}));
  EXPECT_EQ(search.hands, 0);  // no placement looked at
}

TEST(HandSearchStagesTest, TableAtTheDepthsThatReachBelowIt) {
  // The seed 3 cm above the table: the fingertips at 3 to 5 cm past it (5 depths) are below the
  // fingertip clearance; at 2.5 cm and shallower nothing is between the fingers.
  const Eigen::Vector3f seed(0, 0, 0.03f);
  const GraspOptions options = Options();
  const HandPose pose = PoseOver(seed, options);
  EXPECT_EQ(CheckApproach(pose, DepthsFor(false, options), options), std::nullopt);
  EXPECT_EQ(CheckTable(pose, 0.03, -0.04, 0.04, options), Reject::kTable);
  EXPECT_EQ(CheckTable(pose, 0.025, -0.04, 0.04, options), std::nullopt);
  const Search search = SearchAll(AnyCloud(), seed, {}, options);
  EXPECT_TRUE(CountsAre(search.rejects, {{Reject::kTable, 5}, {Reject::kEmpty, 5}}));
  EXPECT_EQ(search.hands, 5 * kPlacements);
}

TEST(HandSearchStagesTest, OffPadsWhenOneSideTouchesBehindItsPad) {
  // The +y sheet ends 1 cm below the seed: 2 to 4 cm short of the pads' 18 mm at the tips.
  const GraspOptions options = DeepOptions();
  PointCloud sheets;
  AddSheetAcrossY(&sheets, -0.015);
  AddRect(&sheets, {-0.01, 0.015, kSeedZ - 0.01}, {0.01, 0.015, kSeedZ}, {0, 1, 0});
  const GraspCloud cloud = Build(sheets, options);
  const Search search = SearchAll(cloud, kSeed, BandOf(cloud, options), options);
  EXPECT_FALSE(search.grasp.has_value());
  EXPECT_TRUE(CountsAre(search.rejects, {{Reject::kOffPads, 2}}));
  EXPECT_EQ(search.hands, 2 * kPlacements);
}

TEST(HandSearchStagesTest, NotAntipodalWhenTheContactNormalsAreAcrossTheClosingLine) {
  // One sheet facing x, spanning the closing direction: its ends' normals are at 90 degrees to
  // the line between them.
  const GraspOptions options = DeepOptions();
  PointCloud sheet;
  AddRect(&sheet, {0.0045, -0.015, kSeedZ - 0.06}, {0.0045, 0.015, kSeedZ}, {1, 0, 0});
  const GraspCloud cloud = Build(sheet, options);
  const Search search = SearchAll(cloud, kSeed, BandOf(cloud, options), options);
  EXPECT_FALSE(search.grasp.has_value());
  EXPECT_TRUE(CountsAre(search.rejects, {{Reject::kNotAntipodal, 2}}));
  EXPECT_EQ(search.hands, 2 * kPlacements);
}

TEST(HandSearchStagesTest, UnstableAtAWidthMaximum) {
  // A 2 cm square held across its diagonal: turned 20 degrees it is 1.7 mm narrower.
  const GraspOptions options = Options();
  const HandPose pose = PoseOver(kSeed, options);
  InnerSpan diamond;
  const double half_diagonal = 0.01 * std::sqrt(2.0);
  for (double t = -1; t <= 1; t += 0.05) {
    const double along = half_diagonal * t, across = half_diagonal * (1 - std::abs(t));
    for (double z : {-0.01, 0.01}) {  // a prism along z: only turns about z narrow it
      diamond.inner.emplace_back(0.02 + along, across, z);
      diamond.inner.emplace_back(0.02 + along, -across, z);
    }
  }
  diamond.width = 2 * half_diagonal;
  EXPECT_EQ(CheckStableWidth(pose, diamond, options), Reject::kUnstable);
  // Two faces 3 cm apart, 2 cm deep and high: turning either way widens it.
  InnerSpan faces;
  for (double x = 0; x <= 0.02; x += 0.002) {
    for (double z : {-0.01, 0.01}) {
      faces.inner.emplace_back(x, -0.015, z);
      faces.inner.emplace_back(x, 0.015, z);
    }
  }
  faces.width = 0.03;
  EXPECT_EQ(CheckStableWidth(pose, faces, options), std::nullopt);
}

TEST(HandSearchStagesTest, UnstableWhenTheFingersHoldOneThinStrip) {
  // Fingers 2 mm high hold one column of voxels of each sheet: turned about the approach, the
  // closing direction narrows the 3 cm span by 1.8 mm.
  GraspOptions options = DeepOptions();
  options.gripper.finger_height_m = 0.002;
  PointCloud sheets;
  AddSheetAcrossY(&sheets, -0.015, 0, 0.02);
  AddSheetAcrossY(&sheets, 0.015, 0, 0.02);
  const GraspCloud cloud = Build(sheets, options);
  const Search search = SearchAll(cloud, kSeed, BandOf(cloud, options), options);
  EXPECT_FALSE(search.grasp.has_value());
  EXPECT_TRUE(CountsAre(search.rejects, {{Reject::kUnstable, 2}}));
  EXPECT_EQ(search.hands, 2 * kPlacements);
}

TEST(HandSearchStagesTest, PalmOrCorridorWhenAPointLiesAboveTheObject) {
  // A lid 8 cm above the seed: clear of the fingers at every depth, inside the palm's approach.
  const GraspOptions options = DeepOptions();
  PointCloud scene;
  AddSheetAcrossY(&scene, -0.015);
  AddSheetAcrossY(&scene, 0.015);
  AddRect(&scene, {-0.03, -0.03, kSeedZ + 0.08}, {0.03, 0.03, kSeedZ + 0.08}, {0, 0, 1});
  const GraspCloud cloud = Build(scene, options);
  const Search search = SearchAll(cloud, kSeed, BandOf(cloud, options), options);
  EXPECT_FALSE(search.grasp.has_value());
  EXPECT_TRUE(CountsAre(search.rejects, {{Reject::kPalmOrCorridor, 2}}));
  EXPECT_EQ(search.hands, 2 * kPlacements);
}

}  // namespace
}  // namespace p2a::grasp::hand_search
