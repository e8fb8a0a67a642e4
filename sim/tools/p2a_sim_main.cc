// p2a-sim: the simulated world from the command line: list the scenario library, render a
// scenario's scan to a data set folder with a contact sheet of the oracle's answers, ask the
// oracle one prompt, and check a grasp by lifting in MuJoCo.
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "common/geometry/scan_planner.h"
#include "common/util/arg_parser.h"
#include "point2act/v1/scene.pb.h"
#include "sim/oracle.h"
#include "sim/scenario.h"
#include "sim/tools/contact_sheet.h"
#include "sim/tools/render_dataset.h"
#ifdef P2A_WITH_PHYSICS
#include "sim/tools/lift_command.h"
#endif

namespace p2a::sim {
namespace {

constexpr char kUsage[] =
    "usage: p2a-sim COMMAND ...\n\n"
    "commands:\n"
    "  list     the built-in scenarios and their prompts\n"
    "  render   render a scenario's scan to a data set folder (p2a-sim render --help)\n"
    "  ask      ask the oracle MLLM one prompt in each scan view (p2a-sim ask --help)\n"
#ifdef P2A_WITH_PHYSICS
    "  lift     execute a grasp in MuJoCo and say whether it lifts (p2a-sim lift --help)\n"
#endif
    ;

int List(const std::vector<std::string>& args) {
  ArgParser parser("p2a-sim list", "Lists the built-in scenarios, each with its prompts.");
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<std::vector<Scenario>> library = LoadBuiltinLibrary(Split::kAll);
  if (!library.ok()) return FailWith(library.status());
  int prompts = 0;
  for (const Scenario& s : *library) {
    std::printf("%s  (%s split, %zu objects, %zu prompts)\n  %s\n", s.name().c_str(),
                s.split.c_str(), s.scene.objects().size() - 1, s.prompts.size(),
                s.scene.proto().description().c_str());
    for (const Prompt& p : s.prompts) {
      std::string targets;
      for (const std::string& t : p.targets) targets += (targets.empty() ? "" : ", ") + t;
      std::printf("    %-20s %-14s \"%s\" -> %s\n", p.id.c_str(),
                  std::string(CategoryName(p.category)).c_str(), p.text.c_str(), targets.c_str());
      ++prompts;
    }
  }
  std::printf("%zu scenarios, %d prompts\n", library->size(), prompts);
  return 0;
}

void AddViewOptions(ArgParser* parser) {
  parser->AddOption("scenario", "built-in scenario name (see p2a-sim list) or scenario JSON file",
                    std::nullopt);
  parser->AddOption("views", "number of scan views", "10");
  parser->AddOption("width", "image width in pixels", "640");
  parser->AddOption("height", "image height in pixels", "360");
  parser->AddFlag("held-out", "use the held-out evaluation views instead of the scan views");
  parser->AddOption("seed", "seed of the depth noise and of the oracle", "0");
  parser->AddOption("preset", "oracle preset: easy, default or hard", "default");
}

struct ViewArgs {
  Scenario scenario;
  ScanRenderOptions render;
  OracleOptions oracle;
};

absl::StatusOr<ViewArgs> ReadViewArgs(const ArgParser& parser) {
  const std::optional<std::string> name = parser.option("scenario");
  if (!name) return absl::InvalidArgumentError("--scenario is required");
  absl::StatusOr<Scenario> scenario = LoadScenario(*name);
  if (!scenario.ok()) return scenario.status();
  ScanRenderOptions render;
  for (auto [option, value] : {std::pair{"views", &render.views}, std::pair{"width", &render.width},
                               std::pair{"height", &render.height}}) {
    absl::StatusOr<int> v = parser.IntOption(option);
    if (!v.ok()) return v.status();
    if (*v < 1 || *v > 4096) {
      return absl::InvalidArgumentError(
          absl::StrFormat("--%s must lie in [1, 4096], got %d", option, *v));
    }
    *value = *v;
  }
  absl::StatusOr<int> seed = parser.IntOption("seed");
  if (!seed.ok()) return seed.status();
  if (*seed < 0)
    return absl::InvalidArgumentError(absl::StrFormat("--seed must be >= 0, got %d", *seed));
  render.seed = static_cast<uint64_t>(*seed);
  render.held_out = parser.flag("held-out");
  absl::StatusOr<OracleOptions> oracle = OraclePreset(*parser.option("preset"));
  if (!oracle.ok()) return oracle.status();
  oracle->seed = render.seed;
  return ViewArgs{*std::move(scenario), render, *oracle};
}

int Render(const std::vector<std::string>& args) {
  ArgParser parser(
      "p2a-sim render --scenario NAME --out DIR [options]",
      "Renders a scenario's scan views (D435i-like camera on the default spherical cap) and\n"
      "writes DIR/transforms.json, images/, depth/ (16-bit PNG, mm), labels/ (16-bit part ids),\n"
      "labels.json and scenario.json. With --contact-sheet, also a PNG grid of the views with\n"
      "the oracle MLLM's answer to every prompt drawn on them.");
  AddViewOptions(&parser);
  parser.AddOption("out", "output data set folder (created)", std::nullopt);
  parser.AddFlag("noise", "add RealSense-like depth noise and dropout (seeded by --seed)");
  parser.AddOption("contact-sheet", "also write the contact sheet to this PNG file", std::nullopt);
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<ViewArgs> view_args = ReadViewArgs(parser);
  if (!view_args.ok()) return FailWith(view_args.status());
  const std::optional<std::string> out = parser.option("out");
  if (!out) return FailWith(absl::InvalidArgumentError("--out is required"));
  view_args->render.depth_noise = parser.flag("noise");

  absl::StatusOr<RenderedScan> scan = RenderScan(view_args->scenario, view_args->render);
  if (!scan.ok()) return FailWith(scan.status());
  if (absl::Status s = WriteScanDataset(view_args->scenario, *scan, *out); !s.ok())
    return FailWith(s);
  std::printf("wrote %zu views of %s to %s\n", scan->frames.size(),
              view_args->scenario.name().c_str(), out->c_str());
  if (const std::optional<std::string> sheet_path = parser.option("contact-sheet")) {
    absl::StatusOr<cv::Mat> sheet =
        MakeContactSheet(view_args->scenario, scan->frames, view_args->oracle);
    if (!sheet.ok()) return FailWith(sheet.status());
    if (!cv::imwrite(*sheet_path, *sheet)) {
      return FailWith(absl::InternalError("cannot write contact sheet " + *sheet_path));
    }
    std::printf("wrote contact sheet %s\n", sheet_path->c_str());
  }
  return 0;
}

int Ask(const std::vector<std::string>& args) {
  ArgParser parser("p2a-sim ask --scenario NAME --prompt ID|TEXT [options]",
                   "Asks the oracle MLLM one prompt in every scan view and prints each answer as\n"
                   "Molmo v1 text, with what it aimed at.");
  AddViewOptions(&parser);
  parser.AddOption("prompt", "prompt id or its exact text (see p2a-sim list)", std::nullopt);
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<ViewArgs> view_args = ReadViewArgs(parser);
  if (!view_args.ok()) return FailWith(view_args.status());
  const Scenario& scenario = view_args->scenario;
  const std::optional<std::string> wanted = parser.option("prompt");
  if (!wanted) return FailWith(absl::InvalidArgumentError("--prompt is required"));
  const Prompt* prompt = scenario.FindPrompt(*wanted);
  if (!prompt) {
    return FailWith(absl::InvalidArgumentError(
        absl::StrFormat("--prompt \"%s\" is neither an id nor the text of a prompt of %s", *wanted,
                        scenario.name())));
  }
  absl::StatusOr<PinholeCamera> camera =
      D435iColorCamera(view_args->render.width, view_args->render.height);
  if (!camera.ok()) return FailWith(camera.status());
  ScanOptions scan = ScanOptionsForWorkspace(scenario.scene.workspace_W().min(),
                                             scenario.scene.workspace_W().max());
  scan.num_views = view_args->render.views;
  absl::StatusOr<std::vector<CameraPose>> poses =
      view_args->render.held_out ? PlanEvaluationViews(scan) : PlanScan(scan);
  if (!poses.ok()) return FailWith(poses.status());
  const Oracle oracle(scenario.scene, view_args->oracle);
  std::printf("\"%s\" (simulated latency %.1f s per answer, not waited here)\n",
              prompt->text.c_str(), oracle.latency_s());
  for (size_t i = 0; i < poses->size(); ++i) {
    absl::StatusOr<OracleAnswer> answer = oracle.Answer(*prompt, *camera, (*poses)[i]);
    if (!answer.ok()) return FailWith(answer.status());
    std::string aimed;
    for (int label : answer->aimed_labels) {
      aimed += (aimed.empty() ? "" : ", ") + scenario.scene.LabelName(label);
    }
    const bool correct = AnswerIsCorrect(scenario.scene, *prompt, *answer, *camera, (*poses)[i]);
    std::printf("view %zu: %-15s %-5s %s  [%s]\n", i,
                std::string(AnswerKindName(answer->kind)).c_str(), correct ? "right" : "wrong",
                ToMolmoV1Text(*answer, prompt->text).c_str(), aimed.c_str());
  }
  return 0;
}

}  // namespace
}  // namespace p2a::sim

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    std::printf("%s", p2a::sim::kUsage);
    return args.empty() ? 2 : 0;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "list") return p2a::sim::List(rest);
  if (args[0] == "render") return p2a::sim::Render(rest);
  if (args[0] == "ask") return p2a::sim::Ask(rest);
#ifdef P2A_WITH_PHYSICS
  if (args[0] == "lift") return p2a::sim::Lift(rest);
#endif
  std::fprintf(stderr, "error: unknown command '%s'\n\n%s", args[0].c_str(), p2a::sim::kUsage);
  return 2;
}
