#include "common/util/arg_parser.h"

#include <gtest/gtest.h>

#include "common/util/text_numbers.h"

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

// docs/CLIENTS.md's `p2a ground` example on a real capture; the Python and Node example clients'
// tests parse the same string the same two ways.
constexpr char kReadmeWorkspace[] = "-0.3,-0.3,0.2,0.3,0.3,0.8";

TEST(ArgParserTest, AValueMayStartWithADash) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"a", "--workspace", kReadmeWorkspace},
        std::vector<std::string>{"a", std::string("--workspace=") + kReadmeWorkspace}}) {
    ArgParser parser = Example();
    parser.AddOption("workspace", "the box", std::nullopt, "xmin,ymin,zmin,xmax,ymax,zmax");
    ASSERT_TRUE(parser.Parse(args).ok()) << args[1];
    EXPECT_EQ(*parser.option("workspace"), kReadmeWorkspace);
    absl::StatusOr<std::vector<double>> box =
        ParseNumbers(*parser.option("workspace"), 6, "--workspace");
    ASSERT_TRUE(box.ok()) << box.status();
    EXPECT_EQ(*box, (std::vector<double>{-0.3, -0.3, 0.2, 0.3, 0.3, 0.8}));
  }
  ArgParser parser = Example();
  parser.AddOption("offset", "a signed number", std::nullopt);
  parser.AddRepeatedOption("prompt", "what to find");
  ASSERT_TRUE(parser
                  .Parse({"a", "--views", "-1", "--offset", "-.5", "--prompt", "-the lid", "--out",
                          "--noise"})
                  .ok());
  EXPECT_EQ(*parser.IntOption("views"), -1);
  EXPECT_EQ(*parser.DoubleOption("offset"), -0.5);
  // The next argument whatever it is, as in the Python and Node clients.
  EXPECT_EQ(parser.options("prompt"), (std::vector<std::string>{"-the lid"}));
  EXPECT_EQ(*parser.option("out"), "--noise");
  EXPECT_FALSE(parser.flag("noise"));
  // A positional too.
  ArgParser positional = Example();
  ASSERT_TRUE(positional.Parse({"-1"}).ok());
  EXPECT_EQ(positional.positional("IN"), "-1");
}

TEST(ArgParserTest, HelpNamesValuesAndHasOneDefaultFormat) {
  ArgParser parser("tool IN [options]", "Does a thing.");
  parser.AddPositional("IN", "input");
  parser.AddOption("views", "how many views", "10");
  parser.AddOption("voxel-size", "voxel edge (default 0.002)", std::nullopt, "METRES");
  parser.AddOption("workspace", "the box", std::nullopt, "xmin,ymin,zmin,xmax,ymax,zmax");
  parser.AddRepeatedOption("prompt", "what to find", "TEXT");
  parser.AddFlag("sweep", "also sweep (default preset)");
  EXPECT_EQ(parser.Help(),
            "usage: tool IN [options]\n"
            "\n"
            "Does a thing.\n"
            "\n"
            "arguments:\n"
            "  IN                     input\n"
            "\n"
            "options:\n"
            "  --views V              how many views (default: 10)\n"
            "  --voxel-size METRES    voxel edge (default: 0.002)\n"
            "  --workspace xmin,ymin,zmin,xmax,ymax,zmax\n"
            "                         the box\n"
            "  --prompt TEXT          what to find (repeatable)\n"
            "  --sweep                also sweep (default preset)\n"
            "  --help                 print this help\n");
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
