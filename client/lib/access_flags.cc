#include "client/lib/access_flags.h"

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/str_format.h"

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

}  // namespace p2a::client
