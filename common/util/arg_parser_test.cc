#include "common/util/arg_parser.h"

#include <gtest/gtest.h>

namespace p2a {
namespace {

ArgParser Example() {
  ArgParser parser("tool IN [options]", "Does a thing.");
  parser.AddPositional("IN", "input");
  parser.AddOption("views", "how many views", "10");
  parser.AddOption("out", "where to write", std::nullopt);
  parser.AddFlag("noise", "add noise");
  return parser;
}

TEST(ArgParserTest, PositionalsOptionsAndFlags) {
  ArgParser parser = Example();
  ASSERT_TRUE(parser.Parse({"scene.json", "--views=4", "--out", "/tmp/x", "--noise"}).ok());
  EXPECT_EQ(parser.positional("IN"), "scene.json");
  EXPECT_EQ(*parser.IntOption("views"), 4);
  EXPECT_EQ(*parser.option("out"), "/tmp/x");
  EXPECT_TRUE(parser.flag("noise"));
}

TEST(ArgParserTest, RepeatedOptionKeepsEveryValueInOrder) {
  ArgParser parser = Example();
  parser.AddRepeatedOption("prompt", "what to find");
  ASSERT_TRUE(parser.Parse({"a", "--prompt", "the mug", "--prompt=the cap"}).ok());
  EXPECT_EQ(parser.options("prompt"), (std::vector<std::string>{"the mug", "the cap"}));
  EXPECT_TRUE(parser.options("views").empty());
  EXPECT_NE(parser.Help().find("(repeatable)"), std::string::npos);
}

TEST(ArgParserTest, DefaultsApply) {
  ArgParser parser = Example();
  ASSERT_TRUE(parser.Parse({"a"}).ok());
  EXPECT_EQ(*parser.IntOption("views"), 10);
  EXPECT_FALSE(parser.option("out"));
  EXPECT_FALSE(parser.flag("noise"));
  EXPECT_NE(parser.Help().find("(default: 10)"), std::string::npos);
}

TEST(ArgParserTest, ErrorsNameTheOptionAndValue) {
  ArgParser a = Example();
  EXPECT_NE(a.Parse({"x", "--frobnicate"}).message().find("--frobnicate"), std::string::npos);
  ArgParser b = Example();
  EXPECT_NE(b.Parse({"x", "--out"}).message().find("--out needs a value"), std::string::npos);
  ArgParser c = Example();
  EXPECT_NE(c.Parse({}).message().find("missing argument IN"), std::string::npos);
  ArgParser d = Example();
  ASSERT_TRUE(d.Parse({"x", "--views", "many"}).ok());
  EXPECT_NE(d.IntOption("views").status().message().find("'many'"), std::string::npos);
  ArgParser e = Example();
  EXPECT_FALSE(e.Parse({"x", "--noise=yes"}).ok());
  ArgParser f = Example();
  EXPECT_FALSE(f.Parse({"x", "y"}).ok());
}

TEST(ArgParserTest, HelpStopsParsing) {
  ArgParser parser = Example();
  int code = -1;
  EXPECT_FALSE(parser.ParseOrExit({"--help"}, &code));
  EXPECT_EQ(code, 0);
  ArgParser bad = Example();
  EXPECT_FALSE(bad.ParseOrExit({"x", "--nope"}, &code));
  EXPECT_EQ(code, 2);
  ArgParser good = Example();
  EXPECT_TRUE(good.ParseOrExit({"x"}, &code));
}

}  // namespace
}  // namespace p2a
