// The grounding method's switches: Paper() and Point2Act(), options.method through
// SettingsFromConfig (and its bad values), and each switch acting on its own stage alone: the
// answer's on FindMethodAnswer, the grasps' on the GraspQuery.
#include "server/pipeline/grounding_method.h"

#include <gmock/gmock.h>
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>

#include "absl/strings/str_format.h"
#include "server/field/answer_test_util.h"
#include "server/pipeline/session_settings.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;
using ::testing::HasSubstr;

TEST(GroundingMethodTest, PaperHasEverySwitchOffAndPoint2ActEveryOneOn) {
  const GroundingMethod paper = GroundingMethod::Paper(), ours = GroundingMethod::Point2Act();
  EXPECT_EQ(ours, GroundingMethod{});
  EXPECT_FALSE(paper.answer_smoothing || paper.answer_centroid || paper.view_vote ||
               paper.sparse_fill || paper.smoothed_ranking || paper.closing_region ||
               paper.relevancy_tiers || paper.answer_first);
  EXPECT_TRUE(ours.answer_smoothing && ours.answer_centroid && ours.view_vote && ours.sparse_fill &&
              ours.smoothed_ranking && ours.closing_region && ours.relevancy_tiers &&
              ours.answer_first);
  EXPECT_EQ(paper.Describe(), "paper");
  EXPECT_EQ(ours.Describe(), "point2act");
  GroundingMethod one = paper;
  one.view_vote = true;
  EXPECT_EQ(one.Describe(), "paper+view_vote");
  GroundingMethod all_but_one = ours;
  all_but_one.sparse_fill = false;
  EXPECT_EQ(all_but_one.Describe(), "point2act-sparse_fill");
}

// FromName reads what Describe writes, every switch alone from either end, and names the value
// and the switches for anything else.
TEST(GroundingMethodTest, FromNameIsDescribesInverse) {
  EXPECT_EQ(GroundingMethod::FromName("paper").value(), GroundingMethod::Paper());
  EXPECT_EQ(GroundingMethod::FromName("point2act").value(), GroundingMethod::Point2Act());
  for (const char* name :
       {"answer_smoothing", "answer_centroid", "view_vote", "sparse_fill", "smoothed_ranking",
        "closing_region", "relevancy_tiers", "answer_first"}) {
    for (const std::string text :
         {std::string("paper+") + name, std::string("point2act-") + name}) {
      const GroundingMethod m = GroundingMethod::FromName(text).value();
      EXPECT_EQ(m.Describe(), text);
    }
  }
  const GroundingMethod two = GroundingMethod::FromName("paper+view_vote+answer_first").value();
  EXPECT_TRUE(two.view_vote && two.answer_first && !two.sparse_fill);
  for (const char* bad : {"", "papers", "paper+vote", "paper+", "point2act-view_vote+x"}) {
    const absl::Status st = GroundingMethod::FromName(bad, "--method").status();
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_NE(st.message().find(absl::StrFormat("--method \"%s\"", bad)), std::string::npos) << st;
    EXPECT_NE(st.message().find("answer_first"), std::string::npos) << st;
  }
}

v1::SessionConfig Config(v1::GroundingMethod method) {
  v1::SessionConfig config;
  config.add_prompts("the handle of the mug");
  config.set_mode(v1::GROUNDING_MODE_RGBD);
  config.mutable_workspace()->mutable_min()->set_z(0);
  config.mutable_workspace()->mutable_max()->set_x(0.5);
  config.mutable_workspace()->mutable_max()->set_y(0.5);
  config.mutable_workspace()->mutable_max()->set_z(0.3);
  config.mutable_options()->set_method(method);
  return config;
}

TEST(GroundingMethodTest, OptionsMethodReachesTheSessionSettings) {
  absl::StatusOr<SessionSettings> settings =
      SettingsFromConfig(Config(v1::GROUNDING_METHOD_UNSPECIFIED), {});
  ASSERT_TRUE(settings.ok()) << settings.status();
  EXPECT_EQ(settings->method, GroundingMethod::Point2Act());
  EXPECT_EQ(settings->options.method(), v1::GROUNDING_METHOD_POINT2ACT);  // the default, filled
  settings = SettingsFromConfig(Config(v1::GROUNDING_METHOD_POINT2ACT), {});
  ASSERT_TRUE(settings.ok()) << settings.status();
  EXPECT_EQ(settings->method, GroundingMethod::Point2Act());
  // Through the wire and JSON and back, paper mode stays paper mode.
  v1::SessionConfig wire;
  ASSERT_TRUE(wire.ParseFromString(Config(v1::GROUNDING_METHOD_PAPER).SerializeAsString()));
  std::string json;
  ASSERT_TRUE(google::protobuf::util::MessageToJsonString(wire, &json).ok());
  EXPECT_THAT(json, HasSubstr("\"GROUNDING_METHOD_PAPER\""));
  v1::SessionConfig parsed;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(json, &parsed).ok());
  settings = SettingsFromConfig(parsed, {});
  ASSERT_TRUE(settings.ok()) << settings.status();
  EXPECT_EQ(settings->method, GroundingMethod::Paper());
  EXPECT_EQ(settings->options.method(), v1::GROUNDING_METHOD_PAPER);
}

TEST(GroundingMethodTest, AnUnknownMethodNamesTheFieldAndTheValue) {
  const absl::StatusOr<SessionSettings> settings =
      SettingsFromConfig(Config(static_cast<v1::GroundingMethod>(7)), {});
  EXPECT_EQ(settings.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(settings.status().message(), HasSubstr("config.options.method: 7;"));
  EXPECT_THAT(settings.status().message(), HasSubstr("GROUNDING_METHOD_PAPER"));
  EXPECT_EQ(FieldOf(settings.status()), "config.options.method");
}

void ExpectSameAnswer(const absl::StatusOr<FieldAnswer>& a, const absl::StatusOr<FieldAnswer>& b) {
  ASSERT_TRUE(a.ok() && b.ok()) << a.status() << " " << b.status();
  EXPECT_EQ(a->best_W, b->best_W);
  EXPECT_EQ(a->surface_W, b->surface_W);
  EXPECT_EQ(a->best_relevancy, b->best_relevancy);
  EXPECT_EQ(a->vote, b->vote);
  ASSERT_EQ(a->modes.size(), b->modes.size());
  for (size_t m = 0; m < a->modes.size(); ++m) {
    EXPECT_EQ(a->modes[m].peak_W, b->modes[m].peak_W) << m;
    EXPECT_EQ(a->modes[m].mass, b->modes[m].mass) << m;
  }
}

// The session's answer with the default method is the one it gave before the switches: FindAnswer
// with its default options and the views, the sparse fill in RGB mode.
TEST(GroundingMethodTest, TheDefaultMethodAnswersAsBefore) {
  const testing::SpikeScene scene = testing::MakeSpikeScene();
  const GroundingMethod ours = GroundingMethod::Point2Act();
  ExpectSameAnswer(
      FindMethodAnswer(scene.cloud, "relevancy_0", ours, v1::GROUNDING_MODE_RGBD, 3, scene.views),
      FindAnswer(scene.cloud, "relevancy_0", {}, scene.views));
  AnswerOptions rgb;
  rgb.sparse_fill = 1.f;
  ExpectSameAnswer(
      FindMethodAnswer(scene.cloud, "relevancy_0", ours, v1::GROUNDING_MODE_RGB, 3, scene.views),
      FindAnswer(scene.cloud, "relevancy_0", rgb, scene.views));
}

TEST(GroundingMethodTest, ThePaperPicksTheRawArgmaxWhereTheViewsVoteForAnotherMode) {
  const testing::SpikeScene scene = testing::MakeSpikeScene();
  const absl::StatusOr<FieldAnswer> ours =
      FindMethodAnswer(scene.cloud, "relevancy_0", GroundingMethod::Point2Act(),
                       v1::GROUNDING_MODE_RGBD, 3, scene.views);
  ASSERT_TRUE(ours.ok()) << ours.status();
  EXPECT_LT((ours->best_W - scene.part_b).norm(), 0.01f);  // where the views point
  const absl::StatusOr<FieldAnswer> paper =
      FindMethodAnswer(scene.cloud, "relevancy_0", GroundingMethod::Paper(),
                       v1::GROUNDING_MODE_RGBD, 3, scene.views);
  ASSERT_TRUE(paper.ok()) << paper.status();
  EXPECT_EQ(paper->surface_W, scene.cloud.points[scene.spike]);
  EXPECT_EQ(paper->best_W, scene.cloud.points[scene.spike]);
  EXPECT_EQ(paper->best_relevancy, 1.f);
  EXPECT_EQ(paper->vote, 0);  // the views were not asked
}

// The prompt's result as the pipeline reports an answer: modes[0] at its surface point.
v1::PromptResult PromptWithAnswer(const FieldAnswer& answer) {
  v1::PromptResult prompt;
  v1::Vec3* p = prompt.add_modes()->mutable_surface_p_w();
  p->set_x(answer.surface_W.x());
  p->set_y(answer.surface_W.y());
  p->set_z(answer.surface_W.z());
  return prompt;
}

bool SameSelection(const GraspQuery& a, const GraspQuery& b) {
  return a.answer_W == b.answer_W && a.rank_by_smoothed_relevancy == b.rank_by_smoothed_relevancy &&
         a.rank_by_closing_region == b.rank_by_closing_region &&
         a.relevancy_tiers == b.relevancy_tiers;
}

// From the paper, each switch turned on alone changes its own stage and nothing else: an
// answer's switch moves the answer (RGB mode, so that the sparse fill acts) and leaves the grasp
// query, a grasp's switch changes the query and leaves the answer to the bit.
TEST(GroundingMethodTest, EachSwitchAloneChangesOnlyItsOwnStage) {
  const testing::SpikeScene scene = testing::MakeSpikeScene();
  auto answer_of = [&](const GroundingMethod& m, v1::GroundingMode mode) {
    return FindMethodAnswer(scene.cloud, "relevancy_0", m, mode, 3, scene.views);
  };
  const absl::StatusOr<FieldAnswer> paper =
      answer_of(GroundingMethod::Paper(), v1::GROUNDING_MODE_RGB);
  ASSERT_TRUE(paper.ok()) << paper.status();
  const v1::PromptResult prompt = PromptWithAnswer(*paper);
  GraspQuery paper_query;
  SetGraspSelection(GroundingMethod::Paper(), prompt, &paper_query);
  EXPECT_FALSE(paper_query.answer_W || paper_query.rank_by_smoothed_relevancy ||
               paper_query.rank_by_closing_region || paper_query.relevancy_tiers);

  struct Switch {
    bool GroundingMethod::*member;
    bool answer_stage;
  };
  for (const Switch& s :
       {Switch{&GroundingMethod::answer_smoothing, true},
        Switch{&GroundingMethod::answer_centroid, true}, Switch{&GroundingMethod::view_vote, true},
        Switch{&GroundingMethod::sparse_fill, true},
        Switch{&GroundingMethod::smoothed_ranking, false},
        Switch{&GroundingMethod::closing_region, false},
        Switch{&GroundingMethod::relevancy_tiers, false},
        Switch{&GroundingMethod::answer_first, false}}) {
    GroundingMethod m = GroundingMethod::Paper();
    m.*s.member = true;
    SCOPED_TRACE(m.Describe());
    const absl::StatusOr<FieldAnswer> answer = answer_of(m, v1::GROUNDING_MODE_RGB);
    ASSERT_TRUE(answer.ok()) << answer.status();
    GraspQuery query;
    SetGraspSelection(m, prompt, &query);
    if (s.answer_stage) {
      EXPECT_NE(answer->best_W, paper->best_W);
      EXPECT_TRUE(SameSelection(query, paper_query));
    } else {
      ExpectSameAnswer(answer, paper);
      EXPECT_FALSE(SameSelection(query, paper_query));
    }
  }
  // The sparse fill is the RGB field's: an RGB-D session's answer stays the paper's.
  GroundingMethod fill = GroundingMethod::Paper();
  fill.sparse_fill = true;
  ExpectSameAnswer(answer_of(fill, v1::GROUNDING_MODE_RGBD),
                   answer_of(GroundingMethod::Paper(), v1::GROUNDING_MODE_RGBD));
  // The answer the grasps that hold it rank first by: the prompt's modes[0].
  GroundingMethod first = GroundingMethod::Paper();
  first.answer_first = true;
  GraspQuery query;
  SetGraspSelection(first, prompt, &query);
  ASSERT_TRUE(query.answer_W);
  EXPECT_TRUE(query.answer_W->isApprox(paper->surface_W.cast<double>()));
  SetGraspSelection(first, v1::PromptResult(), &query);  // no answer: nothing ranks first
  EXPECT_FALSE(query.answer_W);
}

}  // namespace
}  // namespace p2a::server
