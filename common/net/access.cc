#include "common/net/access.h"

#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/support/client_interceptor.h>
#include <openssl/sha.h>

#include <fstream>
#include <sstream>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace p2a::net {
namespace {

constexpr size_t kMinTokenChars = 16;
constexpr int kMaxGrantedPriority = 100;  // the grounding server's own ceiling

std::string Digest(absl::string_view token) {
  unsigned char digest[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(token.data()), token.size(), digest);
  return std::string(reinterpret_cast<const char*>(digest), sizeof(digest));
}

absl::StatusOr<std::string> ReadText(const std::string& path, absl::string_view what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrFormat("%s: cannot read '%s'", what, path));
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// Adds the token to every call's initial metadata.
class BearerInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit BearerInterceptor(const std::string* value) : value_(value) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::PRE_SEND_INITIAL_METADATA)) {
      methods->GetSendInitialMetadata()->emplace(kAuthorizationKey, *value_);
    }
    methods->Proceed();
  }

 private:
  const std::string* value_;
};

class BearerInterceptorFactory final
    : public grpc::experimental::ClientInterceptorFactoryInterface {
 public:
  explicit BearerInterceptorFactory(std::string token) : value_(BearerValue(token)) {}
  grpc::experimental::Interceptor* CreateClientInterceptor(
      grpc::experimental::ClientRpcInfo*) override {
    return new BearerInterceptor(&value_);
  }

 private:
  const std::string value_;
};

}  // namespace

std::string BearerValue(absl::string_view token) { return absl::StrCat("Bearer ", token); }

absl::StatusOr<TokenTable> TokenTable::Load(const std::string& path) {
  absl::StatusOr<std::string> text = ReadText(path, "tokens file");
  if (!text.ok()) return text.status();
  return Parse(*text, path);
}

absl::StatusOr<TokenTable> TokenTable::Parse(absl::string_view text, absl::string_view source) {
  TokenTable table;
  absl::flat_hash_map<std::string, int> line_of_robot;
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line.front() == '#') continue;
    const std::vector<absl::string_view> fields =
        absl::StrSplit(line, absl::ByAnyChar(" \t"), absl::SkipEmpty());
    auto fail = [&](const std::string& why) {
      return absl::InvalidArgumentError(absl::StrFormat("%s:%d: %s", source, line_number, why));
    };
    if (fields.size() != 2 && fields.size() != 3) {
      return fail("expected \"<robot_id> <token> [max_priority=N]\"");
    }
    const std::string robot(fields[0]);
    Caller caller{robot, std::nullopt};
    if (fields.size() == 3) {
      absl::string_view grant = fields[2];
      int priority = -1;
      if (!absl::ConsumePrefix(&grant, "max_priority=") || !absl::SimpleAtoi(grant, &priority) ||
          priority < 0 || priority > kMaxGrantedPriority) {
        return fail(absl::StrFormat("robot '%s': \"%s\" is not max_priority=N with N in [0, %d]",
                                    robot, absl::CHexEscape(fields[2]), kMaxGrantedPriority));
      }
      caller.max_priority = priority;
    }
    if (fields[1].size() < kMinTokenChars) {
      return fail(absl::StrFormat("the token of robot '%s' has %d characters, at least %d needed",
                                  robot, fields[1].size(), kMinTokenChars));
    }
    if (const auto it = line_of_robot.find(robot); it != line_of_robot.end()) {
      return fail(
          absl::StrFormat("robot '%s' is listed again (first on line %d)", robot, it->second));
    }
    line_of_robot[robot] = line_number;
    if (!table.caller_by_digest_.emplace(Digest(fields[1]), std::move(caller)).second) {
      return fail(absl::StrFormat("robot '%s' reuses another robot's token", robot));
    }
  }
  if (table.caller_by_digest_.empty()) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: no robots listed", source));
  }
  return table;
}

absl::StatusOr<std::string> TokenTable::Authenticate(
    const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const {
  absl::StatusOr<Caller> caller = AuthenticateCaller(metadata);
  if (!caller.ok()) return caller.status();
  return std::move(caller->id);
}

absl::StatusOr<Caller> TokenTable::AuthenticateCaller(
    const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const {
  const auto it = metadata.find(kAuthorizationKey);
  if (it == metadata.end()) {
    return absl::UnauthenticatedError(
        "authorization: no token; send metadata \"authorization: Bearer <token>\"");
  }
  const absl::string_view value(it->second.data(), it->second.size());
  absl::string_view token = value;
  if (!absl::ConsumePrefix(&token, "Bearer ") || token.empty()) {
    return absl::UnauthenticatedError("authorization: not of the form \"Bearer <token>\"");
  }
  const auto caller = caller_by_digest_.find(Digest(token));
  if (caller == caller_by_digest_.end()) {
    return absl::UnauthenticatedError("authorization: the token is not one of this server's");
  }
  return caller->second;
}

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> MakeServerCredentials(
    const ServerTls& tls) {
  if (tls.cert_file.empty() && tls.key_file.empty()) return grpc::InsecureServerCredentials();
  if (tls.cert_file.empty() || tls.key_file.empty()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("tls_cert_file and tls_key_file: both or neither, got '%s' and '%s'",
                        tls.cert_file, tls.key_file));
  }
  absl::StatusOr<std::string> cert = ReadText(tls.cert_file, "tls_cert_file");
  if (!cert.ok()) return cert.status();
  absl::StatusOr<std::string> key = ReadText(tls.key_file, "tls_key_file");
  if (!key.ok()) return key.status();
  grpc::SslServerCredentialsOptions options;
  options.pem_key_cert_pairs.push_back({*key, *cert});
  return grpc::SslServerCredentials(options);
}

absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(const std::string& target,
                                                           const ClientAccess& access,
                                                           grpc::ChannelArguments args) {
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  if (!access.root_cert_file.empty()) {
    absl::StatusOr<std::string> roots = ReadText(access.root_cert_file, "tls_root_cert_file");
    if (!roots.ok()) return roots.status();
    grpc::SslCredentialsOptions options;
    options.pem_root_certs = *roots;
    credentials = grpc::SslCredentials(options);
    if (!access.tls_server_name.empty()) args.SetSslTargetNameOverride(access.tls_server_name);
  }
  std::vector<std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>> interceptors;
  if (!access.token.empty()) {
    interceptors.push_back(std::make_unique<BearerInterceptorFactory>(access.token));
  }
  return grpc::experimental::CreateCustomChannelWithInterceptors(target, credentials, args,
                                                                 std::move(interceptors));
}

}  // namespace p2a::net
