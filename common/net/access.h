// Access control shared by the grounding server, the pointing proxy and their clients: per-robot
// bearer tokens in call metadata and TLS credentials from PEM files. A server with no token
// table and no certificate serves anyone in plaintext, as on a robot's own loopback.
#pragma once

#include <grpcpp/channel.h>
#include <grpcpp/security/server_credentials.h>
#include <grpcpp/support/channel_arguments.h>
#include <grpcpp/support/string_ref.h>

#include <map>
#include <memory>
#include <optional>
#include <string>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/net/access_options.h"

namespace p2a::net {

// Call metadata key and value format of a robot's token: "authorization: Bearer <token>".
inline constexpr char kAuthorizationKey[] = "authorization";
std::string BearerValue(absl::string_view token);

// A caller that a token authenticates, and what its line grants.
struct Caller {
  std::string id;
  // The highest GroundingOptions.priority the caller may ask for (the line's "max_priority=N");
  // nullopt where the line grants none, and the service's default cap applies.
  std::optional<int> max_priority;
};

// A server's robots and their tokens. The file has one "<robot_id> <token>" per line, optionally
// followed by "max_priority=N" (N in [0, 100]); blank lines and lines starting with '#' are
// skipped. Tokens are kept as SHA-256 digests only.
class TokenTable {
 public:
  // INVALID_ARGUMENT naming the file and line for a malformed line, a repeated robot or token,
  // or a token shorter than 16 characters; NOT_FOUND for a file that cannot be read.
  static absl::StatusOr<TokenTable> Load(const std::string& path);
  static absl::StatusOr<TokenTable> Parse(absl::string_view text, absl::string_view source);

  // The robot whose token the call's metadata carries. UNAUTHENTICATED (saying what is wrong,
  // never echoing the token) for a missing, malformed or unknown one.
  absl::StatusOr<std::string> Authenticate(
      const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const;
  // As Authenticate, with the caller's grant.
  absl::StatusOr<Caller> AuthenticateCaller(
      const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const;
  size_t size() const { return caller_by_digest_.size(); }

 private:
  absl::flat_hash_map<std::string, Caller> caller_by_digest_;
};

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> MakeServerCredentials(
    const ServerTls& tls);

// A channel to `target` with that access. The token goes in each call's metadata through an
// interceptor, so it reaches plaintext servers too (gRPC's call credentials need TLS).
absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(const std::string& target,
                                                           const ClientAccess& access,
                                                           grpc::ChannelArguments args = {});

}  // namespace p2a::net
