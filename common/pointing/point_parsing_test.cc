#include "common/pointing/point_parsing.h"

#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

namespace p2a {
namespace {

using Eigen::Vector2d;

void ExpectPoints(const absl::StatusOr<std::vector<Vector2d>>& parsed,
                  const std::vector<Vector2d>& expected) {
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  ASSERT_EQ(parsed->size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_NEAR((*parsed)[i].x(), expected[i].x(), 1e-12) << "point " << i;
    EXPECT_NEAR((*parsed)[i].y(), expected[i].y(), 1e-12) << "point " << i;
  }
}

// The error is INVALID_ARGUMENT and its message holds `needle`.
void ExpectError(const absl::StatusOr<std::vector<Vector2d>>& parsed, const std::string& needle) {
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(parsed.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(parsed.status().message()).find(needle), std::string::npos)
      << parsed.status();
}

TEST(MolmoPoints, OnePointInPercent) {
  ExpectPoints(ParseMolmoPoints(R"(<point x="61.5" y="47.7" alt="mug">mug</point>)"),
               {{0.615, 0.477}});
}

TEST(MolmoPoints, SeveralPointsInOneTagAndSeveralTags) {
  ExpectPoints(
      ParseMolmoPoints(
          R"(Here: <points x1="10.0" y1="20.0" x2="30.5" y2="40" alt="pens">pens</points>)"),
      {{0.1, 0.2}, {0.305, 0.4}});
  ExpectPoints(ParseMolmoPoints(R"(<point x="0" y="100" alt="a">a</point> and )"
                                R"(<point x='100' y='0' alt="b">b</point>)"),
               {{0.0, 1.0}, {1.0, 0.0}});
}

TEST(MolmoPoints, ProseIsAnAnswerWithoutPoints) {
  ExpectPoints(ParseMolmoPoints("There are none."), {});
  ExpectPoints(ParseMolmoPoints(""), {});
}

TEST(MolmoPoints, MalformedTagsAreErrorsThatQuoteTheAnswer) {
  ExpectError(ParseMolmoPoints(R"(<point x="61.5" alt="mug">mug</point>)"), "without x and y");
  ExpectError(ParseMolmoPoints(R"(<point x="abc" y="4">)"), "x \"abc\" is not a number");
  ExpectError(ParseMolmoPoints(R"(<point x="150" y="4">)"), "x 150 is outside [0, 100]");
  ExpectError(ParseMolmoPoints(R"(<point x="nan" y="4">)"), "not a number");
  ExpectError(ParseMolmoPoints(R"(<point x="61.5" y="47)"), "no closing quote");
  ExpectError(ParseMolmoPoints(R"(<point x="61.5" y="47")"), "not closed");
  ExpectError(ParseMolmoPoints(R"(<point x=61.5 y="47">)"), "not name=\"value\"");
  ExpectError(ParseMolmoPoints(R"(<points x1="1" y1="2" x2="3">)"), "x2 without y2");
  ExpectError(ParseMolmoPoints(R"(<points alt="x">)"), "without x1, y1");
  // The message quotes the answer.
  ExpectError(ParseMolmoPoints(R"(<point x="150" y="4">)"), R"("<point x="150" y="4">")");
}

TEST(Molmo2Points, CoordsInThousandths) {
  ExpectPoints(ParseMolmo2Points(R"(<points coords="1 1 900 700 2 950 720">cups</points>)"),
               {{0.9, 0.7}, {0.95, 0.72}});
  // Two images' groups, separated by ';'.
  ExpectPoints(ParseMolmo2Points(R"(<points coords="1 1 100 200;2 1 300 400">x</points>)"),
               {{0.1, 0.2}, {0.3, 0.4}});
  ExpectPoints(ParseMolmo2Points("I cannot see it."), {});
}

// Answers as Molmo2 writes them (its model card's point formatter): the coords attribute after
// alt, x and y zero-padded to 3 digits, the tag inside a counting sentence, and for several
// images groups separated by a tab (its default) or ';'.
TEST(Molmo2Points, AnswersAsMolmo2WritesThem) {
  ExpectPoints(ParseMolmo2Points(R"(Counting the <points alt="mugs" coords="1 1 098 629 2 162 )"
                                 R"(640">mugs</points> shows a total of 2.)"),
               {{0.098, 0.629}, {0.162, 0.64}});
  ExpectPoints(ParseMolmo2Points(R"(<points coords="1 1 512 640">the red mug</points>)"),
               {{0.512, 0.64}});
  ExpectPoints(ParseMolmo2Points(R"(<point coords="1 1 050 007">cap</point>)"), {{0.05, 0.007}});
  ExpectPoints(ParseMolmo2Points("<points coords=\"1 1 100 200\t2 3 300 400\">x</points>"),
               {{0.1, 0.2}, {0.3, 0.4}});
  ExpectPoints(ParseMolmo2Points("There are none."), {});
}

TEST(Molmo2Points, MalformedCoordsAreErrors) {
  ExpectError(ParseMolmo2Points(R"(<points coords="1 1 900">)"), "triplets");
  ExpectError(ParseMolmo2Points(R"(<points coords="1 1 900 700 2 950">)"), "triplets");
  ExpectError(ParseMolmo2Points(R"(<points coords="1 1 1200 700">)"), "x 1200 is outside");
  ExpectError(ParseMolmo2Points(R"(<points x1="10" y1="20">)"), "without a coords attribute");
  ExpectError(ParseMolmo2Points(R"(<points coords="">)"), "empty coords");
}

TEST(RoboPointPoints, TuplesInUnitRange) {
  ExpectPoints(ParseRoboPointPoints("[(0.51, 0.35), (0.6, 0.4)]"), {{0.51, 0.35}, {0.6, 0.4}});
  ExpectPoints(ParseRoboPointPoints("  [ ( 1 , 0 ) ]\n"), {{1.0, 0.0}});
  ExpectPoints(ParseRoboPointPoints("[]"), {});
}

TEST(RoboPointPoints, MalformedListsAreErrors) {
  ExpectError(ParseRoboPointPoints("The mug is on the left."), "no [...] list");
  ExpectError(ParseRoboPointPoints("[(0.5, 0.3, 0.2)]"), "does not hold two numbers");
  ExpectError(ParseRoboPointPoints("[(1.5, 0.2)]"), "x 1.5 is outside [0, 1]");
  ExpectError(ParseRoboPointPoints("[(0.5 0.2)]"), "does not hold two numbers");
  ExpectError(ParseRoboPointPoints("[(0.5, 0.2) (0.1, 0.1)]"), "not separated by ','");
  ExpectError(ParseRoboPointPoints("[0.5, 0.2]"), "not an (x, y) tuple");
  ExpectError(ParseRoboPointPoints("[(0.5, 0.2"), "no [...] list");
}

TEST(GeminiPoints, YFirstInThousandthsInsideAFence) {
  ExpectPoints(ParseGeminiPoints("```json\n[{\"point\": [470, 615], \"label\": \"mug\"},\n"
                                 " {\"point\": [0, 1000], \"label\": \"cap\"}]\n```"),
               {{0.615, 0.47}, {1.0, 0.0}});
  ExpectPoints(ParseGeminiPoints("[]"), {});
}

TEST(GeminiPoints, MalformedJsonIsAnError) {
  ExpectError(ParseGeminiPoints("no list here"), "no [...] list");
  ExpectError(ParseGeminiPoints("[{\"point\": [470, 615}]"), "not a JSON array");
  ExpectError(ParseGeminiPoints("[{\"point\": [470]}]"), "[0].point is not a [y, x] pair");
  ExpectError(ParseGeminiPoints("[{\"label\": \"mug\"}]"), "[0].point is not a [y, x] pair");
  ExpectError(ParseGeminiPoints("[{\"point\": [1, 2]}, {\"point\": [\"a\", 2]}]"),
              "[1].point is not");
  ExpectError(ParseGeminiPoints("[{\"point\": [1001, 2]}]"), "[0].point y 1001 is outside");
}

// Qwen2.5-VL's answers, written here after its documented grounding format (a JSON list of
// {"point_2d": [x, y], "label": ...}, x first, in pixels of the image as the model saw it,
// usually inside a ```json fence).
TEST(Qwen25VlPoints, PixelsOfTheImageTheModelSawInsideAFence) {
  const ImageSize seen{644, 476};
  ExpectPoints(ParseQwen25VlPoints("```json\n[\n\t{\"point_2d\": [322, 119], \"label\": \"the red "
                                   "mug\"}\n]\n```",
                                   seen),
               {{0.5, 0.25}});
}

TEST(Qwen25VlPoints, UnfencedSeveralPointsAndNone) {
  const ImageSize seen{644, 476};
  ExpectPoints(ParseQwen25VlPoints(R"([{"point_2d": [161, 357], "label": "mug 1"}, )"
                                   R"({"point_2d": [644, 0], "label": "mug 2"}, )"
                                   R"({"point_2d": [0.5, 476], "label": "mug 3"}])",
                                   seen),
               {{0.25, 0.75}, {1.0, 0.0}, {0.5 / 644, 1.0}});
  ExpectPoints(ParseQwen25VlPoints("```json\n[]\n```", seen), {});
  ExpectPoints(ParseQwen25VlPoints("[]", seen), {});
}

TEST(Qwen25VlPoints, MalformedAnswersAreErrorsNamingWhatIsWrong) {
  const ImageSize seen{644, 476};
  ExpectError(ParseQwen25VlPoints("The mug is on the table.", seen), "Qwen2.5-VL answer has no [");
  ExpectError(ParseQwen25VlPoints("```json\n[{\"point_2d\": [322, 119]\n```", seen),
              "not a JSON array");
  ExpectError(ParseQwen25VlPoints(R"([{"point_2d": [322]}])", seen),
              "[0].point_2d is not an [x, y] pair");
  ExpectError(ParseQwen25VlPoints(R"([{"point_2d": [1, 2]}, {"bbox_2d": [1, 2, 3, 4]}])", seen),
              "[1].point_2d is not an [x, y] pair");
  ExpectError(ParseQwen25VlPoints(R"([{"point_2d": ["322", 119]}])", seen),
              "[0].point_2d is not an [x, y] pair");
  ExpectError(ParseQwen25VlPoints(R"([[322, 119]])", seen), "[0].point_2d is not");
  ExpectError(ParseQwen25VlPoints(R"([{"point_2d": [700, 119]}])", seen),
              "[0].point_2d x 700 is outside [0, 644], the width");
  ExpectError(ParseQwen25VlPoints(R"([{"point_2d": [1, -3]}])", seen),
              "[0].point_2d y -3 is outside [0, 476], the height");
  // Pixels without the size they are in cannot be normalised.
  ExpectError(ParseQwen25VlPoints(R"([{"point_2d": [1, 3]}])", {}),
              "size of the image the model saw is not known");
  ExpectError(ParsePoints(R"([{"point_2d": [1, 3]}])", PointFormat::kQwen25Vl),
              "size of the image the model saw is not known");
}

// Qwen2.5-VL's processor: sides to multiples of 28 (Python's round, half to even), the area
// within [3136, 12845056] pixels.
TEST(Qwen25VlPoints, InputSizeIsTheProcessorsResize) {
  const auto size = [](int w, int h) {
    const ImageSize s = Qwen25VlInputSize({w, h});
    return std::pair(s.width, s.height);
  };
  EXPECT_EQ(size(640, 480), std::pair(644, 476));
  EXPECT_EQ(size(644, 476), std::pair(644, 476));  // already multiples: kept
  EXPECT_EQ(size(70, 42), std::pair(56, 56));      // 2.5 and 1.5 round to even: 2 and 2
  EXPECT_EQ(size(1920, 1080), std::pair(1932, 1092));
  EXPECT_EQ(size(8000, 6000), std::pair(4116, 3080));  // above max_pixels: scaled down, floored
  EXPECT_EQ(size(20, 20), std::pair(56, 56));          // below min_pixels: scaled up, ceiled
  EXPECT_EQ(size(0, 10), std::pair(0, 0));
}

TEST(PointFormat, NamesRoundTripAndDispatch) {
  for (const std::string& name : PointFormatNames()) {
    absl::StatusOr<PointFormat> format = PointFormatFromName(name);
    ASSERT_TRUE(format.ok()) << format.status();
    EXPECT_EQ(PointFormatName(*format), name);
  }
  const absl::StatusOr<PointFormat> bad = PointFormatFromName("llava");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(std::string(bad.status().message()).find("\"llava\""), std::string::npos);
  EXPECT_NE(std::string(bad.status().message()).find("robopoint"), std::string::npos);
  ExpectPoints(ParsePoints("[(0.25, 0.75)]", PointFormat::kRoboPoint), {{0.25, 0.75}});
  ExpectPoints(ParsePoints("[{\"point\": [750, 250]}]", PointFormat::kGemini), {{0.25, 0.75}});
  EXPECT_EQ(PointFormatFromName("qwen2.5-vl").value(), PointFormat::kQwen25Vl);
  ExpectPoints(ParsePoints("[{\"point_2d\": [25, 150]}]", PointFormat::kQwen25Vl, {100, 200}),
               {{0.25, 0.75}});
}

}  // namespace
}  // namespace p2a
