#include "server/pipeline/grounding_method.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/field/nerf/rgb_field.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

// Each switch with its name, in Describe's order, to set.
std::vector<std::pair<const char*, bool*>> MutableSwitches(GroundingMethod& m) {
  return {{"answer_smoothing", &m.answer_smoothing},
          {"answer_centroid", &m.answer_centroid},
          {"view_vote", &m.view_vote},
          {"sparse_fill", &m.sparse_fill},
          {"smoothed_ranking", &m.smoothed_ranking},
          {"closing_region", &m.closing_region},
          {"relevancy_tiers", &m.relevancy_tiers},
          {"answer_first", &m.answer_first}};
}

// Each switch with its name and value, in Describe's order.
std::vector<std::pair<const char*, bool>> Switches(GroundingMethod m) {
  std::vector<std::pair<const char*, bool>> out;
  for (const auto& [name, value] : MutableSwitches(m)) out.emplace_back(name, *value);
  return out;
}

}  // namespace

GroundingMethod GroundingMethod::Paper() {
  GroundingMethod m;
  m.answer_smoothing = m.answer_centroid = m.view_vote = m.sparse_fill = false;
  m.smoothed_ranking = m.closing_region = m.relevancy_tiers = m.answer_first = false;
  return m;
}

std::string GroundingMethod::Describe() const {
  const std::vector<std::pair<const char*, bool>> switches = Switches(*this);
  int on = 0;
  for (const auto& [name, value] : switches) on += value;
  // Named from the nearer end, so that one switch on or off reads as one word.
  const bool from_paper = 2 * on < static_cast<int>(switches.size());
  std::string out = from_paper ? "paper" : "point2act";
  for (const auto& [name, value] : switches) {
    if (value == from_paper) absl::StrAppend(&out, from_paper ? "+" : "-", name);
  }
  return out;
}

absl::StatusOr<GroundingMethod> GroundingMethod::FromName(std::string_view name,
                                                          std::string_view field) {
  const auto bad = [&](std::string_view why) {
    std::string names;
    GroundingMethod any;
    for (const auto& [n, value] : MutableSwitches(any))
      absl::StrAppend(&names, names.empty() ? "" : ", ", n);
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s \"%s\": %s; write paper or point2act, then +switch or -switch per switch (%s)", field,
        name, why, names));
  };
  const size_t end = name.find_first_of("+-");
  const std::string_view base = name.substr(0, end);
  GroundingMethod method;
  if (base == "paper") {
    method = Paper();
  } else if (base != "point2act") {
    return bad("it names no method");
  }
  for (size_t at = end; at != std::string_view::npos;) {
    const size_t next = name.find_first_of("+-", at + 1);
    const std::string_view token =
        name.substr(at + 1, next == std::string_view::npos ? next : next - at - 1);
    bool* target = nullptr;
    for (const auto& [n, value] : MutableSwitches(method)) {
      if (token == n) target = value;
    }
    if (target == nullptr) return bad(absl::StrFormat("no switch is named \"%s\"", token));
    *target = name[at] == '+';
    at = next;
  }
  return method;
}

absl::StatusOr<GroundingMethod> MethodFromProto(v1::GroundingMethod method) {
  switch (method) {
    case v1::GROUNDING_METHOD_UNSPECIFIED:
    case v1::GROUNDING_METHOD_POINT2ACT:
      return GroundingMethod::Point2Act();
    case v1::GROUNDING_METHOD_PAPER:
      return GroundingMethod::Paper();
    default:
      return absl::InvalidArgumentError(
          absl::StrFormat("config.options.method: %d; choose GROUNDING_METHOD_POINT2ACT or "
                          "GROUNDING_METHOD_PAPER",
                          static_cast<int>(method)));
  }
}

AnswerOptions MethodAnswerOptions(const GroundingMethod& method, v1::GroundingMode mode,
                                  int max_modes) {
  AnswerOptions options;
  options.max_modes = max_modes;
  options.smoothing = method.answer_smoothing;
  options.centroid = method.answer_centroid;
  if (mode == v1::GROUNDING_MODE_RGB && method.sparse_fill) {
    options.sparse_fill = RgbField::kAnswerSparseFill;
  }
  return options;
}

absl::StatusOr<FieldAnswer> FindMethodAnswer(const PointCloud& cloud, const std::string& channel,
                                             const GroundingMethod& method, v1::GroundingMode mode,
                                             int max_modes, const std::vector<ViewAnswer>& views) {
  const std::vector<ViewAnswer> none;
  return FindAnswer(cloud, channel, MethodAnswerOptions(method, mode, max_modes),
                    method.view_vote ? views : none);
}

void SetGraspSelection(const GroundingMethod& method, const v1::PromptResult& prompt,
                       GraspQuery* query) {
  std::optional<Eigen::Vector3d> answer_W;
  if (prompt.modes_size() > 0) {
    const v1::Vec3& answer = prompt.modes(0).surface_p_w();
    answer_W = Eigen::Vector3d(answer.x(), answer.y(), answer.z());
  }
  SetGraspSelection(method, answer_W, query);
}

void SetGraspSelection(const GroundingMethod& method,
                       const std::optional<Eigen::Vector3d>& answer_W, GraspQuery* query) {
  query->rank_by_smoothed_relevancy = method.smoothed_ranking;
  query->rank_by_closing_region = method.closing_region;
  query->relevancy_tiers = method.relevancy_tiers;
  query->answer_W.reset();
  if (method.answer_first) query->answer_W = answer_W;
}

}  // namespace p2a::server
