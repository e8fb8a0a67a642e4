#include "sim/oracle.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "common/geometry/scan_planner.h"
#include "sim/oracle_eval.h"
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

TEST(OracleKindTest, NamesHaveDistinctFirstLetters) {
  std::set<char> letters;
  for (int k = 0; k < kNumAnswerKinds; ++k) {
    const std::string_view name = AnswerKindName(static_cast<Kind>(k));
    ASSERT_FALSE(name.empty()) << k;
    EXPECT_TRUE(letters.insert(name[0]).second) << name;
  }
}

TEST(OracleDescribeTest, NamesTheWorld) {
  const std::string line = OraclePreset("default").value().Describe();
  EXPECT_EQ(line.rfind("oracle: rho 0.25, confusion ", 0), 0u) << line;
  EXPECT_NE(line.find("noise 1.5 px"), std::string::npos) << line;
  EXPECT_NE(OracleOptions().Describe().find("rho 0.00"), std::string::npos);
}

// Statistics of the error model over the built-in library: every prompt in every default scan
// view, at half resolution (thresholds scale with the image).
class OracleLibraryTest : public ::testing::Test {
 protected:
  struct Scene {
    const Scenario* scenario;
    std::vector<ViewGroundTruth> views;
  };

  static void SetUpTestSuite() {
    library_ = new std::vector<Scenario>(LoadBuiltinLibrary(Split::kTuning).value());
    scenes_ = new std::vector<Scene>();
    const PinholeCamera camera = D435iColorCamera(320, 180).value();
    for (const Scenario& s : *library_) {
      Scene scene{&s, {}};
      const ScanOptions scan =
          ScanOptionsForWorkspace(s.scene.workspace_W().min(), s.scene.workspace_W().max());
      const std::vector<CameraPose> poses = PlanScan(scan).value();
      for (const CameraPose& pose : poses) {
        scene.views.push_back(ViewGroundTruth::Compute(s.scene, camera, pose).value());
      }
      scenes_->push_back(std::move(scene));
    }
  }
  static void TearDownTestSuite() {
    delete scenes_;
    delete library_;
  }

  // Target pixels seen in a view, counted at 640x360 as the options' pixel thresholds are.
  static double TargetPixels(const ViewGroundTruth& view, const Prompt& prompt,
                             const OracleOptions& options) {
    double pixels = 0;
    for (int l : prompt.target_labels) {
      if (PartVisible(view, l, options)) pixels += view.visible_pixels(l);
    }
    return pixels * 640.0 * 360.0 / (view.camera().width() * view.camera().height());
  }

  static std::vector<Scenario>* library_;
  static std::vector<Scene>* scenes_;
};

std::vector<Scenario>* OracleLibraryTest::library_ = nullptr;
std::vector<OracleLibraryTest::Scene>* OracleLibraryTest::scenes_ = nullptr;

// With misreading and the per-view effects off, the oracle is the independent-error model: the
// counts p2a-bench oracle --preset default gave before they existed (486 of 640 on the tuning
// split's first 8 scenes, bench/RESULTS.md; these are its 10).
TEST_F(OracleLibraryTest, WithTheNewEffectsOffAnswersAreTheIndependentModels) {
  for (const OracleOptions& options : {OracleOptions(), OraclePreset("v1-default").value()}) {
    OracleEvalOptions eval;
    eval.oracle = options;
    const OracleEvalResult result = EvaluateOracle(*library_, eval).value();
    EXPECT_EQ(result.all.answers, 800);
    EXPECT_EQ(result.all.correct, 610);
    const int old_kinds[4] = {665, 106, 15, 14};
    for (int k = 0; k < kNumAnswerKinds; ++k) {
      EXPECT_EQ(result.all.by_kind[k], k < 4 ? old_kinds[k] : 0) << AnswerKindName(Kind(k));
    }
    EXPECT_EQ(result.misread.misread, 0);
  }
}

TEST_F(OracleLibraryTest, AtRhoOneEveryPromptThatCanBeMisreadIsAndAtZeroNone) {
  int prompts = 0, misread = 0;
  for (const Scenario& s : *library_) {
    for (const Prompt& p : s.prompts) {
      // Whether some wrong part exists at all: a confuser, another part of a target's object, or
      // another object than the table and the targets'.
      std::set<int> target_objects;
      for (int l : p.target_labels) target_objects.insert(s.scene.PartOfLabel(l).object_index);
      bool can = !p.confuser_labels.empty();
      for (int o : target_objects) {
        for (int part : s.scene.objects()[o].part_indices) {
          can |= std::find(p.target_labels.begin(), p.target_labels.end(), part + 1) ==
                 p.target_labels.end();
        }
      }
      can |=
          static_cast<int>(s.scene.objects().size()) > 1 + static_cast<int>(target_objects.size());
      EXPECT_EQ(!MisreadingCandidates(s.scene, p).empty(), can) << p.text;
      for (uint64_t seed = 0; seed < 10; ++seed) {
        OracleOptions o;
        o.seed = seed;
        o.correlation = 1;
        const std::optional<Misreading> m = OracleMisreading(s.scene, p, o);
        ++prompts;
        misread += m.has_value();
        EXPECT_EQ(m.has_value(), can) << p.text;
        if (m) {
          ASSERT_FALSE(m->labels.empty());
          for (int l : m->labels) {
            EXPECT_EQ(std::count(p.target_labels.begin(), p.target_labels.end(), l), 0)
                << p.text << ": a misreading points at a target";
          }
        }
        o.correlation = 0;
        EXPECT_FALSE(OracleMisreading(s.scene, p, o).has_value());
      }
    }
  }
  EXPECT_EQ(prompts, 800);
  EXPECT_GT(misread, 600);
}

TEST_F(OracleLibraryTest, MisreadShareFollowsRhoAndRaisingRhoOnlyAddsMisreadings) {
  int prompts = 0, at_quarter = 0, at_half = 0;
  std::set<int> sources;
  for (const Scenario& s : *library_) {
    for (const Prompt& p : s.prompts) {
      for (uint64_t seed = 0; seed < 10; ++seed) {
        OracleOptions o;
        o.seed = seed;
        o.correlation = 0.25;
        const std::optional<Misreading> quarter = OracleMisreading(s.scene, p, o);
        o.correlation = 0.5;
        const std::optional<Misreading> half = OracleMisreading(s.scene, p, o);
        ++prompts;
        at_quarter += quarter.has_value();
        at_half += half.has_value();
        if (quarter) {
          sources.insert(static_cast<int>(quarter->source));
          ASSERT_TRUE(half.has_value()) << p.text;
          EXPECT_EQ(half->labels, quarter->labels);
        }
      }
    }
  }
  // Binomial over 800 draws: the standard deviation of the share is 0.015 at 0.25.
  EXPECT_GE(static_cast<double>(at_quarter) / prompts, 0.20);
  EXPECT_LE(static_cast<double>(at_quarter) / prompts, 0.30);
  EXPECT_GE(static_cast<double>(at_half) / prompts, 0.44);
  EXPECT_LE(static_cast<double>(at_half) / prompts, 0.56);
  EXPECT_EQ(sources.size(), 3u);  // confusers, whole objects and salient objects all occur
}

TEST_F(OracleLibraryTest, MisreadPromptsAgreeOnTheirWrongPartAcrossViews) {
  OracleOptions o = OraclePreset("default").value();
  o.correlation = 1;
  int visible = 0, agree = 0, misread_answers = 0, correct = 0, answers = 0;
  for (const Scene& scene : *scenes_) {
    const Oracle oracle(scene.scenario->scene, o);
    for (const Prompt& p : scene.scenario->prompts) {
      const std::optional<Misreading> m = OracleMisreading(scene.scenario->scene, p, o);
      ASSERT_TRUE(m.has_value());
      for (const ViewGroundTruth& view : scene.views) {
        const OracleAnswer a = oracle.Answer(p, view);
        ++answers;
        correct += AnswerIsCorrect(scene.scenario->scene, p, a, view.camera(), view.pose());
        if (!MisreadingVisible(view, *m, o)) {
          EXPECT_NE(a.kind, Kind::kMisread);
          continue;
        }
        ++visible;
        EXPECT_EQ(a.kind, Kind::kMisread);
        misread_answers += a.kind == Kind::kMisread;
        agree += AnswerLandsOn(view, a, m->labels);
      }
    }
  }
  EXPECT_GT(visible, answers / 2);
  EXPECT_EQ(misread_answers, visible);
  EXPECT_GT(static_cast<double>(agree) / visible, 0.8);
  // A misread prompt is wrong in most views, so the oracle as a whole is.
  EXPECT_LT(static_cast<double>(correct) / answers, 0.4);
}

TEST_F(OracleLibraryTest, SlipsToTheWholeObjectAreMoreCommonOnSmallParts) {
  OracleOptions o;
  o.confusion_probability = 0;
  o.slip_max_probability = 1;
  o.slip_full_pixels = 2000;
  int small = 0, small_slips = 0, large = 0, large_slips = 0, slips = 0, slips_correct = 0;
  for (uint64_t seed = 0; seed < 3; ++seed) {
    o.seed = seed;
    for (const Scene& scene : *scenes_) {
      const Oracle oracle(scene.scenario->scene, o);
      for (const Prompt& p : scene.scenario->prompts) {
        for (const ViewGroundTruth& view : scene.views) {
          const double pixels = TargetPixels(view, p, o);
          if (pixels == 0) continue;
          const OracleAnswer a = oracle.Answer(p, view);
          const bool slip = a.kind == Kind::kObjectSlip;
          if (slip) {
            ASSERT_EQ(a.aimed_labels.size(), 1u);
            EXPECT_EQ(std::count(p.target_labels.begin(), p.target_labels.end(), a.aimed_labels[0]),
                      0);
            bool on_target_object = false;
            for (int l : p.target_labels) {
              on_target_object |= scene.scenario->scene.PartOfLabel(l).object_index ==
                                  scene.scenario->scene.PartOfLabel(a.aimed_labels[0]).object_index;
            }
            EXPECT_TRUE(on_target_object) << p.text;
            ++slips;
            // Only where the other part covers the target's occlusion-free mask can it count.
            slips_correct +=
                AnswerIsCorrect(scene.scenario->scene, p, a, view.camera(), view.pose());
          }
          if (pixels < 600) {
            ++small;
            small_slips += slip;
          } else if (pixels > 1500) {
            ++large;
            large_slips += slip;
          }
        }
      }
    }
  }
  ASSERT_GT(small, 100);
  ASSERT_GT(large, 100);
  const double small_rate = static_cast<double>(small_slips) / small;
  const double large_rate = static_cast<double>(large_slips) / large;
  EXPECT_GT(small_rate, 0.3);
  EXPECT_GT(small_rate, 3 * large_rate);
  EXPECT_LT(slips_correct, 0.1 * slips);
}

TEST_F(OracleLibraryTest, SmallTargetsAreMissedAndThinOnesOvershot) {
  OracleOptions o;
  o.confusion_probability = 0;
  o.pixel_noise_px = 0;
  o.small_miss_max_probability = 1;
  o.thin_miss_probability = 1;
  int missed = 0, behind = 0, single_off = 0;
  for (const Scene& scene : *scenes_) {
    const Oracle oracle(scene.scenario->scene, o);
    for (const Prompt& p : scene.scenario->prompts) {
      for (const ViewGroundTruth& view : scene.views) {
        const OracleAnswer a = oracle.Answer(p, view);
        if (a.kind == Kind::kSmallMissed) {
          ++missed;
          EXPECT_TRUE(a.points.empty());
          EXPECT_LT(TargetPixels(view, p, o), o.small_full_pixels);
        } else if (a.kind == Kind::kBehindThinPart) {
          ++behind;
          // One point sits past a target's rim, on whatever part is seen there: off the target
          // where there is only one.
          int off = 0;
          for (size_t i = 0; i < a.aimed_pixels.size(); ++i) {
            const int seen = view.labels().at<uint16_t>(static_cast<int>(a.aimed_pixels[i].y()),
                                                        static_cast<int>(a.aimed_pixels[i].x()));
            EXPECT_EQ(seen, a.aimed_labels[i]);
            off += std::count(p.target_labels.begin(), p.target_labels.end(), seen) == 0;
          }
          if (p.target_labels.size() == 1) {
            EXPECT_EQ(off, 1) << p.text;
            single_off += off == 1;
          }
        }
      }
    }
  }
  EXPECT_GT(missed, 5);
  EXPECT_GT(single_off, 5);
}

TEST_F(OracleLibraryTest, PluralAnswersGainAWrongPoint) {
  OracleOptions o;
  o.confusion_probability = 0;
  o.plural_wrong_probability = 1;
  int plural = 0, correct = 0, clean_plural = 0;
  for (const Scene& scene : *scenes_) {
    const Oracle oracle(scene.scenario->scene, o);
    for (const Prompt& p : scene.scenario->prompts) {
      for (const ViewGroundTruth& view : scene.views) {
        const OracleAnswer a = oracle.Answer(p, view);
        if (a.kind != Kind::kExtraWrongPoint) {
          // Plural answers stay clean only where no wrong part shows to add.
          clean_plural += a.points.size() > 1;
          continue;
        }
        ++plural;
        ASSERT_GE(a.aimed_labels.size(), 3u);
        const int last = a.aimed_labels.back();
        EXPECT_EQ(std::count(p.target_labels.begin(), p.target_labels.end(), last), 0);
        // Only where the wrong part covers a target's occlusion-free mask can it count.
        correct += AnswerIsCorrect(scene.scenario->scene, p, a, view.camera(), view.pose());
      }
    }
  }
  EXPECT_GT(plural, 50);
  EXPECT_LT(correct, 0.1 * plural);
  EXPECT_LT(clean_plural, 0.1 * plural);
}

TEST_F(OracleLibraryTest, SameSeedSameAnswersOtherSeedOtherAnswers) {
  OracleOptions o = OraclePreset("default").value();
  OracleOptions other = o;
  other.seed = 1;
  int differ = 0;
  for (const Scene& scene : *scenes_) {
    const Oracle a(scene.scenario->scene, o), b(scene.scenario->scene, o);
    const Oracle c(scene.scenario->scene, other);
    for (const Prompt& p : scene.scenario->prompts) {
      for (const ViewGroundTruth& view : scene.views) {
        const OracleAnswer x = a.Answer(p, view), y = b.Answer(p, view), z = c.Answer(p, view);
        ASSERT_EQ(x.kind, y.kind);
        ASSERT_EQ(x.points, y.points);
        ASSERT_EQ(x.aimed_labels, y.aimed_labels);
        differ += x.points != z.points;
      }
    }
  }
  EXPECT_GT(differ, 500);
}

// Seed 0 is what the benchmark and the library test report; the next seeds keep calibration from
// resting on one lucky draw of the misreadings.
TEST_F(OracleLibraryTest, DefaultAccuracyOverSeedsIsLikeARealMllm) {
  double sum = 0;
  const int seeds = 3;
  for (int seed = 0; seed < seeds; ++seed) {
    OracleEvalOptions eval;
    eval.oracle = OraclePreset("default").value();
    eval.oracle.seed = seed;
    const OracleEvalResult result = EvaluateOracle(*library_, eval).value();
    EXPECT_GT(result.misread.misread, 0) << seed;
    sum += result.all.accuracy();
  }
  EXPECT_GE(sum / seeds, 0.65);
  EXPECT_LE(sum / seeds, 0.80);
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
