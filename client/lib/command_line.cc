#include "client/lib/command_line.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"

namespace p2a::client {

void AddAccessOptions(ArgParser* parser) {
  parser->AddOption("token-file",
                    "file holding this robot's token for servers started with --tokens "
                    "(default: $P2A_TOKEN, else none)",
                    std::nullopt);
  parser->AddOption("tls-root-cert", "PEM roots to check the server's TLS certificate: use TLS",
                    std::nullopt);
  parser->AddOption("tls-server-name",
                    "the name the server's certificate carries, where not the address's host",
                    std::nullopt);
}

absl::StatusOr<net::ClientAccess> AccessFromOptions(const ArgParser& parser) {
  net::ClientAccess access;
  access.root_cert_file = parser.option("tls-root-cert").value_or("");
  if (!access.root_cert_file.empty() && !std::ifstream(access.root_cert_file)) {
    return absl::NotFoundError(
        absl::StrFormat("--tls-root-cert: cannot read '%s'", access.root_cert_file));
  }
  access.tls_server_name = parser.option("tls-server-name").value_or("");
  if (std::optional<std::string> path = parser.option("token-file")) {
    std::ifstream in(*path);
    if (!in) return absl::NotFoundError(absl::StrFormat("--token-file: cannot read '%s'", *path));
    std::stringstream text;
    text << in.rdbuf();
    access.token = std::string(absl::StripAsciiWhitespace(text.str()));
    if (access.token.empty()) {
      return absl::InvalidArgumentError(absl::StrFormat("--token-file: '%s' is empty", *path));
    }
  } else if (const char* token = std::getenv("P2A_TOKEN"); token != nullptr) {
    access.token = std::string(absl::StripAsciiWhitespace(token));
  }
  return access;
}

absl::StatusOr<point2act::v1::GroundingMode> ParseMode(const std::string& mode) {
  namespace v1 = point2act::v1;
  if (mode == "rgbd") return v1::GROUNDING_MODE_RGBD;
  if (mode == "rgb") return v1::GROUNDING_MODE_RGB;
  if (mode == "single-view") return v1::GROUNDING_MODE_SINGLE_VIEW;
  return absl::InvalidArgumentError(
      absl::StrFormat("--mode: '%s' is not one of rgbd, rgb, single-view", mode));
}

absl::StatusOr<point2act::v1::Workspace> ParseWorkspace(const std::string& text) {
  const std::vector<std::string> parts = absl::StrSplit(text, ',');
  double v[6] = {};
  bool ok = parts.size() == 6;
  for (size_t i = 0; ok && i < 6; ++i) {
    ok = absl::SimpleAtod(parts[i], &v[i]) && std::isfinite(v[i]);
  }
  if (!ok || !(v[0] < v[3] && v[1] < v[4] && v[2] < v[5])) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "--workspace: '%s' is not xmin,ymin,zmin,xmax,ymax,zmax (six numbers in metres, each max "
        "above its min)",
        text));
  }
  point2act::v1::Workspace w;
  w.mutable_min()->set_x(v[0]);
  w.mutable_min()->set_y(v[1]);
  w.mutable_min()->set_z(v[2]);
  w.mutable_max()->set_x(v[3]);
  w.mutable_max()->set_y(v[4]);
  w.mutable_max()->set_z(v[5]);
  return w;
}

void AddTaskOptions(ArgParser* parser) {
  parser->AddOption("handover-human",
                    "safe handover to a human hand at X,Y,Z (metres, robot base frame): prompt "
                    "1 says where to hold the tool, prompt 2 which part is dangerous",
                    std::nullopt);
  parser->AddFlag("pick-place",
                  "pick and place: prompt 1 says what to pick up, prompt 2 where to put it");
}

absl::StatusOr<std::optional<point2act::v1::TaskSpec>> TaskFromOptions(const ArgParser& parser) {
  const std::optional<std::string> human = parser.option("handover-human");
  if (human && parser.flag("pick-place")) {
    return absl::InvalidArgumentError("--handover-human and --pick-place: give one task");
  }
  point2act::v1::TaskSpec task;
  if (parser.flag("pick-place")) {
    task.mutable_pick_place();
    return task;
  }
  if (!human) return std::nullopt;
  const std::vector<std::string> parts = absl::StrSplit(*human, ',');
  double v[3] = {};
  bool ok = parts.size() == 3;
  for (size_t i = 0; ok && i < 3; ++i)
    ok = absl::SimpleAtod(parts[i], &v[i]) && std::isfinite(v[i]);
  if (!ok) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--handover-human: '%s' is not X,Y,Z (three numbers in metres)", *human));
  }
  point2act::v1::Vec3* p = task.mutable_handover()->mutable_human_p_w();
  p->set_x(v[0]);
  p->set_y(v[1]);
  p->set_z(v[2]);
  return task;
}

std::string DescribeTask(const point2act::v1::GroundingResult& result) {
  auto vec = [](const point2act::v1::Vec3& v) {
    return absl::StrFormat("(%.3f, %.3f, %.3f)", v.x(), v.y(), v.z());
  };
  if (result.task().has_handover()) {
    const point2act::v1::HandoverResult& h = result.task().handover();
    return absl::StrFormat(
        "handover: grasp %d held at %s, dangerous part at %s; handover at %s (flange %s), "
        "dangerous part %.1f deg away from the human\n",
        h.grasp_index(), vec(h.held_p_w()), vec(h.dangerous_p_w()), vec(h.handover_p_w()),
        vec(h.x_wf().translation()), h.angle_rad() * 180 / M_PI);
  }
  if (!result.task().empty_reason().empty()) {
    return absl::StrFormat("task: no plan: %s\n", result.task().empty_reason());
  }
  if (!result.task().has_pick_place()) return "";
  const point2act::v1::PickPlaceResult& pp = result.task().pick_place();
  std::string out = absl::StrFormat(
      "pick and place: grasp %d, held object %.3f m across, %.3f m tall, %d place pose(s)%s\n",
      pp.grasp_index(), 2 * pp.footprint_radius_m(), pp.object_height_m(), pp.places_size(),
      pp.places().empty() ? ": " + pp.empty_reason() : "");
  for (int i = 0; i < pp.places_size(); ++i) {
    const point2act::v1::PlaceCandidate& c = pp.places(i);
    absl::StrAppend(&out,
                    absl::StrFormat("  place %d: spot %s, relevancy %.2f, flange %s\n", i,
                                    vec(c.spot_w()), c.relevancy(), vec(c.x_wf().translation())));
  }
  return out;
}

}  // namespace p2a::client
