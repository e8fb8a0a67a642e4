// The geometric graspability judge: small scenes with a known answer, and the built-in library's
// not_graspable reasons checked against it.
#include "sim/graspability.h"

#include <gtest/gtest.h>

#include <iostream>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "sim/scenario.h"

namespace p2a::sim {
namespace {

// A scene of one object "thing" (parts as JSON) on the usual table, as a scenario.
Scenario OneObject(const std::string& parts) {
  const std::string json = absl::StrFormat(R"json({
  "scene": {
    "name": "one_object",
    "workspace": {"min": {"x": 0.3, "y": -0.25, "z": 0}, "max": {"x": 0.8, "y": 0.25, "z": 0.3}},
    "table": {"top_center": {"x": 0.55}, "size": {"x": 1.0, "y": 0.9, "z": 0.04},
              "color": {"r": 0.7, "g": 0.5, "b": 0.3}},
    "objects": [{"name": "thing", "pose": {"translation": {"x": 0.55, "y": 0.0}},
                 "parts": [%s]}]
  }
})json",
                                           parts);
  return ParseScenarioJson(json, "one_object").value();
}

// A part "name" of one primitive, JSON.
std::string Part(const std::string& name, double z, const std::string& primitive,
                 const std::string& xy = "\"x\": 0, \"y\": 0") {
  return absl::StrFormat(
      R"({"name": "%s", "color": {"r": 0.5, "g": 0.5, "b": 0.5},
          "primitives": [{"pose": {"translation": {%s, "z": %g}}, %s}]})",
      name, xy, z, primitive);
}

std::string BoxJson(double x, double y, double z) {
  return absl::StrFormat(R"("box": {"size": {"x": %g, "y": %g, "z": %g}})", x, y, z);
}

Graspability Judge(const Scenario& s, const std::string& part) {
  return JudgeGraspability(s.scene, s.scene.LabelOf(part).value()).value();
}

TEST(GraspabilityTest, AThreeCentimetreCylinderIsGraspable) {
  const Scenario s =
      OneObject(Part("can", 0.04, R"("cylinder": {"radius": 0.015, "length": 0.08})"));
  const Graspability g = Judge(s, "thing/can");
  EXPECT_TRUE(g.graspable()) << g.why;
  EXPECT_NEAR(g.width, 0.03, 0.002);
  EXPECT_NEAR(g.approach_W.z(), -1, 1e-9);  // from above, found first
  EXPECT_GE(g.tip_center_W.z(), 0.001);
}

TEST(GraspabilityTest, ATenCentimetreBoxIsTooWide) {
  const Scenario s = OneObject(Part("crate", 0.05, BoxJson(0.1, 0.1, 0.1)));
  const Graspability g = Judge(s, "thing/crate");
  EXPECT_EQ(g.verdict, GraspVerdict::kTooWide) << g.why;
  EXPECT_NE(g.why.find("fits the 8.0 cm opening"), std::string::npos) << g.why;
}

TEST(GraspabilityTest, ATwoMillimetreSheetIsFlat) {
  const Scenario s = OneObject(Part("sheet", 0.001, BoxJson(0.05, 0.03, 0.002)));
  const Graspability g = Judge(s, "thing/sheet");
  EXPECT_EQ(g.verdict, GraspVerdict::kFlat) << g.why;
  EXPECT_NE(g.why.find("2.0 mm"), std::string::npos) << g.why;
}

TEST(GraspabilityTest, ThinButOnTheTableIsBlockedByTheTable) {
  // 1 cm tall and 12 cm wide: closing across its thickness needs a finger under it.
  const Scenario s = OneObject(Part("tile", 0.005, BoxJson(0.12, 0.12, 0.01)));
  const Graspability g = Judge(s, "thing/tile");
  EXPECT_EQ(g.verdict, GraspVerdict::kBlocked) << g.why;
  EXPECT_NE(g.why.find("the table"), std::string::npos) << g.why;
}

TEST(GraspabilityTest, APartInsideTallWallsIsUnreachable) {
  // The 3 cm cylinder above, 4 cm tall, in a 10 cm square of 12 cm walls: the 20 cm palm does
  // not fit between them and the 5.4 cm fingers do not reach down past them.
  std::string parts = Part("can", 0.02, R"("cylinder": {"radius": 0.015, "length": 0.04})");
  const double h = 0.12, t = 0.006, half = 0.05 + t / 2;
  const double walls[4][4] = {{half, 0, t, 2 * half + t},
                              {-half, 0, t, 2 * half + t},
                              {0, half, 2 * half - t, t},
                              {0, -half, 2 * half - t, t}};
  for (int i = 0; i < 4; ++i) {
    const double* w = walls[i];
    parts += "," + Part(absl::StrFormat("wall%d", i), h / 2, BoxJson(w[2], w[3], h),
                        absl::StrFormat("\"x\": %g, \"y\": %g", w[0], w[1]));
  }
  const Scenario s = OneObject(parts);
  const Graspability g = Judge(s, "thing/can");
  EXPECT_EQ(g.verdict, GraspVerdict::kBlocked) << g.why;
  EXPECT_NE(g.why.find("thing/wall"), std::string::npos) << g.why;
  // Each wall alone is 6 mm thick and clear on its outside: graspable.
  EXPECT_TRUE(Judge(s, "thing/wall0").graspable());
}

TEST(GraspabilityTest, ALabelOfNoPartIsAnError) {
  const Scenario s = OneObject(Part("crate", 0.05, BoxJson(0.1, 0.1, 0.1)));
  const absl::Status status = JudgeGraspability(s.scene, 7).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("label must lie in [1, 3)"), std::string::npos) << status;
}

TEST(GraspabilityTest, IntersectsPrimitivesExactly) {
  const Shape ball = Shape::Sphere(0.02), bar = Shape::Capsule(0.01, 0.1);
  const Shape brick = Shape::Box(Eigen::Vector3d(0.04, 0.04, 0.02));
  const Shape can = Shape::Cylinder(0.03, 0.1);
  const auto at = [](double x, double y, double z) {
    return RigidTransform::FromTranslation(Eigen::Vector3d(x, y, z));
  };
  EXPECT_TRUE(PrimitivesIntersect(ball, at(0, 0, 0), ball, at(0.039, 0, 0)));
  EXPECT_FALSE(PrimitivesIntersect(ball, at(0, 0, 0), ball, at(0.041, 0, 0)));
  EXPECT_TRUE(PrimitivesIntersect(ball, at(0, 0, 0), ball, at(0.041, 0, 0), 0.002));
  // A 4 cm square brick turned 45 degrees about z points a corner 2.83 cm along x, where a
  // cylinder of radius 3 cm beside it touches it.
  const RigidTransform turned(Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitZ()).matrix(),
                              Eigen::Vector3d::Zero());
  const double corner = 0.02 * std::sqrt(2.0);
  EXPECT_TRUE(PrimitivesIntersect(brick, turned, can, at(corner + 0.029, 0, 0)));
  EXPECT_FALSE(PrimitivesIntersect(brick, turned, can, at(corner + 0.031, 0, 0)));
  // A capsule lying along x over the cylinder's top (z 0.05): its underside at z - 0.01.
  const RigidTransform lying(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).matrix(),
                             Eigen::Vector3d(0.05, 0, 0.059));
  EXPECT_TRUE(PrimitivesIntersect(bar, lying, can, at(0, 0, 0)));
  EXPECT_FALSE(PrimitivesIntersect(bar, RigidTransform(lying.rotation(), {0.05, 0, 0.061}), can,
                                   at(0, 0, 0)));
}

// Every scenario of the built-in library, grounding and task scenes, in both splits.
std::vector<Scenario> WholeLibrary() {
  std::vector<Scenario> all = LoadBuiltinLibrary(Split::kAll).value();
  std::vector<Scenario> tasks = LoadBuiltinTaskLibrary(Split::kAll).value();
  for (Scenario& s : tasks) all.push_back(std::move(s));
  return all;
}

// Whether the prompt names what a task puts down or points away (a task's second prompt), not
// something to hold: its targets need no grasp.
bool IsSecondPromptOfATask(const Scenario& s, int prompt) {
  for (const Task& t : s.tasks) {
    if (t.second_prompt == prompt) return true;
  }
  return false;
}

// The geometry's verdict on each target of a prompt, one line each.
std::string Verdicts(const Scenario& s, const Prompt& p, bool* any_graspable) {
  std::string out;
  *any_graspable = false;
  for (int label : p.target_labels) {
    const Graspability g = JudgeGraspability(s.scene, label).value();
    *any_graspable |= g.graspable();
    absl::StrAppendFormat(&out, "\n  %s: %s, %s", s.scene.LabelName(label), VerdictName(g.verdict),
                          g.why);
  }
  return out;
}

// A prompt with a not_graspable reason has no graspable target; one without has at least one
// except a task's second prompt, which names no grasp.
TEST(GraspabilityLibraryTest, ReasonsAgreeWithTheGeometry) {
  std::set<std::string> disagreements;
  for (const Scenario& s : WholeLibrary()) {
    for (int i = 0; i < static_cast<int>(s.prompts.size()); ++i) {
      const Prompt& p = s.prompts[i];
      const std::string where = s.name() + "/" + p.id;
      bool any = false;
      const std::string verdicts = Verdicts(s, p, &any);
      if (!p.not_graspable.empty()) {
        EXPECT_FALSE(any) << where << " says \"" << p.not_graspable << "\"" << verdicts;
      } else if (!any && !IsSecondPromptOfATask(s, i)) {
        disagreements.insert(where);
        std::cout << "no target graspable and no reason given: " << where << verdicts << "\n";
      }
    }
  }
  EXPECT_TRUE(disagreements.empty());
}

// The validation split holds graspable targets only: every one of them, not just one a prompt.
TEST(GraspabilityLibraryTest, EveryValidationTargetIsGraspable) {
  int targets = 0;
  const std::vector<Scenario> validation = LoadBuiltinLibrary(Split::kValidation).value();
  for (const Scenario& s : validation) {
    for (const Prompt& p : s.prompts) {
      for (int label : p.target_labels) {
        const Graspability g = JudgeGraspability(s.scene, label).value();
        EXPECT_TRUE(g.graspable()) << s.name() << "/" << p.id << " " << s.scene.LabelName(label)
                                   << ": " << VerdictName(g.verdict) << ", " << g.why;
        ++targets;
      }
    }
  }
  EXPECT_GE(targets, 48);
}

}  // namespace
}  // namespace p2a::sim
