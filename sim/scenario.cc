#include "sim/scenario.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <set>
#include <sstream>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "google/protobuf/util/json_util.h"
#include "point2act/v1/scene.pb.h"
#include "sim/embedded_scenarios.h"

namespace p2a::sim {
namespace {

namespace pb = ::point2act::v1;

std::string Normalized(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

absl::StatusOr<std::vector<int>> ResolveParts(
    const SceneModel& scene, const std::string& field,
    const google::protobuf::RepeatedPtrField<std::string>& names) {
  std::vector<int> labels;
  for (int i = 0; i < names.size(); ++i) {
    absl::StatusOr<int> label = scene.LabelOf(names[i]);
    if (!label.ok()) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s[%d] names no part of scene \"%s\": \"%s\" (write object/part)", field,
                          i, scene.name(), names[i]));
    }
    if (std::find(labels.begin(), labels.end(), *label) != labels.end()) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s[%d] repeats \"%s\"", field, i, names[i]));
    }
    labels.push_back(*label);
  }
  return labels;
}

}  // namespace

std::string_view CategoryName(PromptCategory category) {
  return category == PromptCategory::kPartLevel ? "part-level" : "context-level";
}

const Prompt* Scenario::FindPrompt(std::string_view id_or_text) const {
  for (const Prompt& p : prompts) {
    if (p.id == id_or_text) return &p;
  }
  const std::string wanted = Normalized(id_or_text);
  for (const Prompt& p : prompts) {
    if (Normalized(p.text) == wanted) return &p;
  }
  return nullptr;
}

std::string_view SplitName(Split split) {
  switch (split) {
    case Split::kTuning:
      return "tuning";
    case Split::kValidation:
      return "validation";
    case Split::kAll:
      return "all";
  }
  return "unknown";
}

absl::StatusOr<Split> ParseSplit(std::string_view name, std::string_view field) {
  for (Split split : {Split::kTuning, Split::kValidation, Split::kAll}) {
    if (name == SplitName(split)) return split;
  }
  return absl::InvalidArgumentError(
      absl::StrFormat("%s must be tuning, validation or all, got \"%s\"", field, name));
}

bool InSplit(const Scenario& scenario, Split split) {
  return split == Split::kAll || scenario.split == SplitName(split);
}

absl::StatusOr<Scenario> ScenarioFromProto(const pb::Scenario& proto) {
  absl::StatusOr<SceneModel> scene = SceneModel::Create(proto.scene());
  if (!scene.ok()) return scene.status();
  Scenario scenario{*std::move(scene), {}, std::make_shared<const pb::Scenario>(proto), {}, {}};
  if (!proto.split().empty()) {
    absl::StatusOr<Split> split = ParseSplit(proto.split());
    if (!split.ok() || *split == Split::kAll) {
      return absl::InvalidArgumentError(
          absl::StrFormat("split must be tuning, validation or empty, got \"%s\"", proto.split()));
    }
    scenario.split = proto.split();
  }
  std::set<std::string> ids;
  for (int i = 0; i < proto.prompts_size(); ++i) {
    const pb::Prompt& p = proto.prompts(i);
    const std::string field = absl::StrFormat("prompts[%d]", i);
    if (p.id().empty()) return absl::InvalidArgumentError(field + ".id must not be empty");
    if (!ids.insert(p.id()).second) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s.id \"%s\" is used twice", field, p.id()));
    }
    if (Normalized(p.text()).empty()) {
      return absl::InvalidArgumentError(field + ".text must not be empty");
    }
    Prompt prompt;
    prompt.id = p.id();
    prompt.text = p.text();
    switch (p.category()) {
      case pb::PROMPT_CATEGORY_PART_LEVEL:
        prompt.category = PromptCategory::kPartLevel;
        break;
      case pb::PROMPT_CATEGORY_CONTEXT_LEVEL:
        prompt.category = PromptCategory::kContextLevel;
        break;
      default:
        return absl::InvalidArgumentError(absl::StrFormat(
            "%s.category must be PROMPT_CATEGORY_PART_LEVEL or PROMPT_CATEGORY_CONTEXT_LEVEL, got "
            "%d",
            field, p.category()));
    }
    if (p.targets_size() == 0) {
      return absl::InvalidArgumentError(field + ".targets must name at least one part");
    }
    absl::StatusOr<std::vector<int>> targets =
        ResolveParts(scenario.scene, field + ".targets", p.targets());
    if (!targets.ok()) return targets.status();
    absl::StatusOr<std::vector<int>> confusers =
        ResolveParts(scenario.scene, field + ".confusers", p.confusers());
    if (!confusers.ok()) return confusers.status();
    for (int j = 0; j < p.confusers_size(); ++j) {
      if (std::find(targets->begin(), targets->end(), (*confusers)[j]) != targets->end()) {
        return absl::InvalidArgumentError(
            absl::StrFormat("%s.confusers[%d] \"%s\" is also a target", field, j, p.confusers(j)));
      }
    }
    prompt.targets.assign(p.targets().begin(), p.targets().end());
    prompt.confusers.assign(p.confusers().begin(), p.confusers().end());
    prompt.not_graspable = p.not_graspable();
    prompt.target_labels = *std::move(targets);
    prompt.confuser_labels = *std::move(confusers);
    scenario.prompts.push_back(std::move(prompt));
  }
  std::set<std::string> task_ids;
  for (int i = 0; i < proto.tasks_size(); ++i) {
    const pb::ScenarioTask& t = proto.tasks(i);
    const std::string field = absl::StrFormat("tasks[%d]", i);
    if (t.id().empty() || !task_ids.insert(t.id()).second) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s.id \"%s\" must be non-empty and unique", field, t.id()));
    }
    Task task;
    task.id = t.id();
    switch (t.kind()) {
      case pb::ScenarioTask::KIND_HANDOVER:
        task.kind = Task::Kind::kHandover;
        if (!t.has_human_p_w()) {
          return absl::InvalidArgumentError(field + ".human_p_W: a handover needs it");
        }
        task.human_W = {t.human_p_w().x(), t.human_p_w().y(), t.human_p_w().z()};
        break;
      case pb::ScenarioTask::KIND_PICK_PLACE:
        task.kind = Task::Kind::kPickPlace;
        break;
      default:
        return absl::InvalidArgumentError(absl::StrFormat(
            "%s.kind must be KIND_HANDOVER or KIND_PICK_PLACE, got %d", field, t.kind()));
    }
    const std::pair<const char*, const std::string*> refs[] = {
        {"grasp_prompt", &t.grasp_prompt()}, {"second_prompt", &t.second_prompt()}};
    for (const auto& [name, id_ptr] : refs) {
      const std::string& id = *id_ptr;  // a plain reference: clang 14 captures no bindings
      auto it = std::find_if(scenario.prompts.begin(), scenario.prompts.end(),
                             [&](const Prompt& p) { return p.id == id; });
      if (it == scenario.prompts.end()) {
        return absl::InvalidArgumentError(
            absl::StrFormat("%s.%s \"%s\" is no prompt id of the scenario", field, name, id));
      }
      (std::string_view(name) == "grasp_prompt" ? task.grasp_prompt : task.second_prompt) =
          static_cast<int>(it - scenario.prompts.begin());
    }
    scenario.tasks.push_back(std::move(task));
  }
  return scenario;
}

absl::StatusOr<Scenario> ParseScenarioJson(std::string_view json, std::string_view source) {
  pb::Scenario proto;
  const auto status = google::protobuf::util::JsonStringToMessage(
      google::protobuf::StringPiece(json.data(), json.size()), &proto);
  if (!status.ok()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: not a point2act.v1.Scenario: %s", source,
                        std::string(status.message().data(), status.message().size())));
  }
  absl::StatusOr<Scenario> scenario = ScenarioFromProto(proto);
  if (!scenario.ok()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %s", source, std::string(scenario.status().message())));
  }
  return scenario;
}

absl::StatusOr<Scenario> LoadScenarioFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return absl::NotFoundError(absl::StrFormat("cannot open scenario file %s", path.string()));
  }
  std::stringstream text;
  text << in.rdbuf();
  return ParseScenarioJson(text.str(), path.string());
}

std::vector<std::string> BuiltinScenarioNames() {
  std::vector<std::string> names;
  for (const internal::EmbeddedFile& f : internal::EmbeddedScenarioFiles()) {
    names.emplace_back(f.name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

absl::StatusOr<Scenario> LoadBuiltinScenario(std::string_view name) {
  for (const internal::EmbeddedFile& f : internal::EmbeddedScenarioFiles()) {
    if (f.name == name) return ParseScenarioJson(f.contents, absl::StrFormat("builtin:%s", name));
  }
  std::string known;
  for (const std::string& n : BuiltinScenarioNames()) known += (known.empty() ? "" : ", ") + n;
  return absl::NotFoundError(
      absl::StrFormat("no built-in scenario \"%s\" (built in: %s)", name, known));
}

namespace {

absl::StatusOr<std::vector<Scenario>> LoadBuiltinScenarios(bool with_tasks, Split split) {
  std::vector<Scenario> library;
  for (const std::string& name : BuiltinScenarioNames()) {
    absl::StatusOr<Scenario> s = LoadBuiltinScenario(name);
    if (!s.ok()) return s.status();
    if (s->tasks.empty() != with_tasks && InSplit(*s, split)) library.push_back(*std::move(s));
  }
  return library;
}

}  // namespace

absl::StatusOr<std::vector<Scenario>> LoadBuiltinLibrary(Split split) {
  return LoadBuiltinScenarios(false, split);
}

absl::StatusOr<std::vector<Scenario>> LoadBuiltinTaskLibrary(Split split) {
  return LoadBuiltinScenarios(true, split);
}

absl::StatusOr<Scenario> LoadScenario(std::string_view name_or_path) {
  const std::vector<std::string> names = BuiltinScenarioNames();
  if (std::find(names.begin(), names.end(), name_or_path) != names.end()) {
    return LoadBuiltinScenario(name_or_path);
  }
  const std::filesystem::path path{std::string(name_or_path)};
  if (std::filesystem::exists(path)) return LoadScenarioFile(path);
  return LoadBuiltinScenario(name_or_path);  // its error lists the built-in names
}

std::string ScenarioToJson(const Scenario& scenario) {
  std::string json;
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(*scenario.proto, &json, options);
  return json;
}

}  // namespace p2a::sim
