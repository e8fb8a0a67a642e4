#include "client/lib/server_target.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <sys/socket.h>

#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"

namespace p2a::client {
namespace {

// The first IPv4 and the first IPv6 address of `host` (either may stay empty).
struct Addresses {
  std::string v4, v6;
};

absl::StatusOr<Addresses> Resolve(const std::string& host) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  const int error = getaddrinfo(host.c_str(), nullptr, &hints, &found);
  if (error != 0) return absl::NotFoundError(gai_strerror(error));
  Addresses out;
  for (const addrinfo* a = found; a != nullptr; a = a->ai_next) {
    char text[INET6_ADDRSTRLEN] = {};
    if (a->ai_family == AF_INET && out.v4.empty()) {
      inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(a->ai_addr)->sin_addr, text,
                sizeof(text));
      out.v4 = text;
    } else if (a->ai_family == AF_INET6 && out.v6.empty()) {
      inet_ntop(AF_INET6, &reinterpret_cast<const sockaddr_in6*>(a->ai_addr)->sin6_addr, text,
                sizeof(text));
      out.v6 = text;
    }
  }
  freeaddrinfo(found);
  return out;
}

}  // namespace

absl::StatusOr<std::string> ServerTarget(const std::string& servers, const std::string& option) {
  const std::string text(absl::StripAsciiWhitespace(servers));
  if (text.empty()) return absl::InvalidArgumentError(option + ": empty; give host:port");
  for (const char* scheme : {"dns:", "ipv4:", "ipv6:", "unix:", "unix-abstract:", "xds:"}) {
    if (absl::StartsWith(text, scheme)) return text;
  }
  if (!absl::StrContains(text, ',')) return text;

  std::vector<std::string> v4, v6;
  bool all_v4 = true, all_v6 = true;
  int n = 0;
  for (absl::string_view piece : absl::StrSplit(text, ',')) {
    const std::string entry(absl::StripAsciiWhitespace(piece));
    auto bad = [&](const std::string& why) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s: entry %d \"%s\" of \"%s\" %s", option, n, entry, text, why));
    };
    const size_t colon = entry.rfind(':');
    const bool bracketed = absl::StartsWith(entry, "[");
    if (colon == std::string::npos || (bracketed && colon < entry.find(']'))) {
      return bad("has no port; give host:port");
    }
    std::string host = entry.substr(0, colon);
    const std::string port = entry.substr(colon + 1);
    int number = 0;
    if (port.empty() || port.find_first_not_of("0123456789") != std::string::npos ||
        !absl::SimpleAtoi(port, &number) || number < 1 || number > 65535) {
      return bad("has port \"" + port + "\"; give a number in [1, 65535]");
    }
    if (bracketed && host.size() >= 2 && host.back() == ']') host = host.substr(1, host.size() - 2);
    if (host.empty()) return bad("has no host");
    absl::StatusOr<Addresses> found = Resolve(host);
    if (!found.ok()) return bad("does not resolve: " + std::string(found.status().message()));
    all_v4 = all_v4 && !found->v4.empty();
    all_v6 = all_v6 && !found->v6.empty();
    v4.push_back(found->v4 + ":" + port);
    v6.push_back("[" + found->v6 + "]:" + port);
    ++n;
  }
  if (all_v4) return "ipv4:" + absl::StrJoin(v4, ",");
  if (all_v6) return "ipv6:" + absl::StrJoin(v6, ",");
  return absl::InvalidArgumentError(absl::StrFormat(
      "%s: \"%s\" mixes hosts with only IPv4 and only IPv6 addresses; list numeric addresses of "
      "one family, or give one dns:/// name",
      option, text));
}

const std::string& BalancedServiceConfig() {
  static const std::string* const config = new std::string(R"({
    "loadBalancingConfig": [{"round_robin": {}}],
    "healthCheckConfig": {"serviceName": ""}
  })");
  return *config;
}

}  // namespace p2a::client
