// The grasp benchmark's judgement of a trial, on the breakfast scene: the red mug's handle is the
// target part; its body is the same object, the spoon another one.
#include "bench/grasp_outcome.h"

#include <gtest/gtest.h>

#include "sim/ground_truth.h"
#include "sim/scenario.h"

namespace p2a::bench {
namespace {

class GraspOutcomeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scenario_ = sim::LoadBuiltinScenario("breakfast_table").value();
    handle_ = scene().LabelOf("red_mug/handle").value();
    body_ = scene().LabelOf("red_mug/body").value();
    spoon_ = scene().LabelOf("spoon/handle").value();
    mug_ = scene().PartOfLabel(handle_).object_index;
    spoon_object_ = scene().PartOfLabel(spoon_).object_index;
  }
  const sim::SceneModel& scene() const { return scenario_.scene; }
  TrialScore Score(TrialFacts facts) const { return ScoreTrial(scene(), {handle_}, facts); }

  sim::Scenario scenario_;
  int handle_ = 0, body_ = 0, spoon_ = 0, mug_ = 0, spoon_object_ = 0;
};

// Facts of an executed grasp: what each pad held once closed, the object that rose most, Lift.
TrialFacts Executed(std::vector<int> pad0, std::vector<int> pad1, int lifted, bool lift,
                    bool answer_on_target = true) {
  return {true, answer_on_target, {std::move(pad0), std::move(pad1)}, lifted, lift};
}

TEST_F(GraspOutcomeTest, LiftedByTheTargetPartSucceedsInEveryColumn) {
  const TrialScore s = Score(Executed({handle_}, {body_, handle_}, mug_, true));
  EXPECT_TRUE(s.object);
  EXPECT_TRUE(s.part);
  EXPECT_TRUE(s.lift);
  EXPECT_EQ(s.failure, GraspFailure::kNone);
}

TEST_F(GraspOutcomeTest, TargetPartHeldButNotLiftedIsASlip) {
  const TrialScore s = Score(Executed({handle_}, {handle_}, mug_, false));
  EXPECT_TRUE(s.part);
  EXPECT_FALSE(s.lift);
  EXPECT_EQ(s.failure, GraspFailure::kSlip);
}

TEST_F(GraspOutcomeTest, OtherPartOfTheObjectIsObjectButNotPart) {
  // Lifted by the body: the object is right, the part is not, so Lift does not count either.
  const TrialScore right_answer = Score(Executed({body_}, {body_}, mug_, true));
  EXPECT_TRUE(right_answer.object);
  EXPECT_FALSE(right_answer.part);
  EXPECT_FALSE(right_answer.lift);
  EXPECT_EQ(right_answer.failure, GraspFailure::kGeometry);
  EXPECT_EQ(Score(Executed({body_}, {body_}, mug_, true, false)).failure,
            GraspFailure::kLocalization);
}

// Part: both pads on the target part. One pad on the handle and the other on the body holds the
// mug, but not by its handle.
TEST_F(GraspOutcomeTest, PartNeedsBothPadsOnTheTargetPart) {
  const TrialScore s = Score(Executed({handle_}, {body_}, mug_, true));
  EXPECT_TRUE(s.object);
  EXPECT_FALSE(s.part);
  EXPECT_FALSE(s.lift);
  EXPECT_EQ(s.failure, GraspFailure::kGeometry);
}

// A grasp that brushes the named part while it holds its neighbour: one pad grazes the mug's
// handle, both hold the spoon, and the spoon comes up. Under the old rule (any finger touched a
// target at any time) this was Object, Part and, had the mug risen, Lift.
TEST_F(GraspOutcomeTest, BrushingTheNamedPartWhileHoldingItsNeighbourScoresNothing) {
  const TrialScore spoon_up = Score(Executed({spoon_, handle_}, {spoon_}, spoon_object_, true));
  EXPECT_FALSE(spoon_up.object);
  EXPECT_FALSE(spoon_up.part);
  EXPECT_FALSE(spoon_up.lift);
  // Even when the physics' risen object is the mug (dragged up by the spoon), no pad pair holds it.
  const TrialScore dragged = Score(Executed({spoon_, handle_}, {spoon_}, mug_, true));
  EXPECT_FALSE(dragged.object || dragged.part || dragged.lift);
}

// Object: one target object under both pads; a pad on the mug and one on the spoon is neither.
TEST_F(GraspOutcomeTest, ObjectNeedsBothPadsOnTheTargetObject) {
  const TrialScore s = Score(Executed({body_}, {spoon_}, mug_, true));
  EXPECT_FALSE(s.object);
  EXPECT_FALSE(s.part);
  EXPECT_FALSE(s.lift);
}

// Lift: Part, and the object that rose (and stayed held) is the target's.
TEST_F(GraspOutcomeTest, LiftNeedsPartAndTheTargetObjectRisenAndHeld) {
  EXPECT_FALSE(Score(Executed({handle_}, {handle_}, spoon_object_, true)).lift);
  EXPECT_FALSE(Score(Executed({handle_}, {handle_}, mug_, false)).lift);
  EXPECT_TRUE(Score(Executed({handle_}, {handle_}, mug_, true)).lift);
}

TEST_F(GraspOutcomeTest, WrongObjectLiftedIsNoSuccess) {
  const TrialScore s = Score(Executed({spoon_}, {spoon_}, spoon_object_, true, false));
  EXPECT_FALSE(s.object);
  EXPECT_FALSE(s.part);
  EXPECT_FALSE(s.lift);
  EXPECT_EQ(s.failure, GraspFailure::kLocalization);
}

TEST_F(GraspOutcomeTest, TableAndNothingTouchedAreMisses) {
  // A blocked approach leaves the pads empty; the table top is no object.
  EXPECT_EQ(Score(Executed({}, {}, -1, false)).failure, GraspFailure::kGeometry);
  const TrialScore table = Score(Executed({1}, {1}, -1, false));
  EXPECT_FALSE(table.object);
  EXPECT_EQ(table.failure, GraspFailure::kGeometry);
}

TEST_F(GraspOutcomeTest, NoGraspComesFirst) {
  TrialFacts facts = Executed({handle_}, {handle_}, mug_, true);
  facts.grasp_found = false;
  const TrialScore s = Score(facts);
  EXPECT_FALSE(s.object || s.part || s.lift);
  EXPECT_EQ(s.failure, GraspFailure::kNoGrasp);
  EXPECT_EQ(GraspFailureName(s.failure), "no_grasp");
}

TEST_F(GraspOutcomeTest, PointOnTargetNeedsTheNearestPartToBeATarget) {
  const std::vector<Eigen::Vector3d> on_handle = sim::SamplePartSurface(scene(), handle_, 5, 1);
  for (const Eigen::Vector3d& p : on_handle) EXPECT_TRUE(PointOnTarget(scene(), {handle_}, p));
  const std::vector<Eigen::Vector3d> on_spoon = sim::SamplePartSurface(scene(), spoon_, 5, 1);
  for (const Eigen::Vector3d& p : on_spoon) EXPECT_FALSE(PointOnTarget(scene(), {handle_}, p));
  // 5 cm above the handle: too far from any part to count.
  EXPECT_FALSE(PointOnTarget(scene(), {handle_}, on_handle[0] + Eigen::Vector3d(0, 0, 0.05)));
}

TEST(LiftableTest, FlatObjectsAreNotLiftableByConstruction) {
  const sim::Scenario spill = sim::LoadBuiltinScenario("kitchen_spill").value();
  const auto object_of = [&](const char* part) {
    return spill.scene.PartOfLabel(spill.scene.LabelOf(part).value()).object_index;
  };
  EXPECT_FALSE(LiftableByConstruction(spill.scene, object_of("coffee_spill/puddle")));
  EXPECT_TRUE(LiftableByConstruction(spill.scene, object_of("sponge/foam")));
  EXPECT_TRUE(LiftableByConstruction(spill.scene, object_of("kettle/handle")));
  EXPECT_FALSE(LiftableByConstruction(spill.scene, 0));  // the table
}

TEST(NearestIndexTest, PicksTheNearestAndTheEarlierOfTies) {
  const std::vector<Eigen::Vector3d> centres = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}};
  EXPECT_EQ(NearestIndex(centres, {0.9, 0.1, 0}), 1u);
  EXPECT_EQ(NearestIndex(centres, {0.1, 0.2, 0}), 0u);
  EXPECT_FALSE(NearestIndex({}, {0, 0, 0}).has_value());
}

}  // namespace
}  // namespace p2a::bench
