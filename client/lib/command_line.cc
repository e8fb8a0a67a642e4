#include "client/lib/command_line.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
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

}  // namespace p2a::client
