#include "server/service/server_config.h"

#include <google/protobuf/util/json_util.h>

#include "absl/strings/ascii.h"
#include "absl/strings/str_format.h"
#include "common/io/image_codec.h"
#include "common/net/access.h"
#include "common/util/host_port.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

absl::StatusOr<int64_t> Count(int64_t value, int64_t fallback, int64_t min, int64_t max,
                              std::string_view field) {
  if (value == 0) value = fallback;
  if (value < min || value > max) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %d is outside [%d, %d]", field, value, min, max));
  }
  return value;
}

absl::StatusOr<absl::Duration> Seconds(double value, double fallback, std::string_view field) {
  if (value == 0) value = fallback;
  if (!(value > 0) || value > 7 * 86400) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %g s must be positive and at most a week", field, value));
  }
  // A positive value below the Duration's resolution would become a zero timeout or TTL, which
  // fails every call (or drops every session) at once (fuzz/config_fuzzer's invariant).
  const absl::Duration duration = absl::Seconds(value);
  if (duration <= absl::ZeroDuration()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %g s is too short to measure (below a nanosecond)", field, value));
  }
  return duration;
}

}  // namespace

absl::StatusOr<v1::GroundingServerConfig> ParseServerConfig(std::string_view json,
                                                            std::string_view source) {
  v1::GroundingServerConfig config;
  const auto status = google::protobuf::util::JsonStringToMessage(json, &config);
  if (!status.ok()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: not a GroundingServerConfig: %s", source, status.ToString()));
  }
  return config;
}

absl::StatusOr<v1::GroundingServerConfig> ReadServerConfigFile(const std::filesystem::path& path) {
  absl::StatusOr<std::string> text = ReadFileBytes(path);
  if (!text.ok()) return text.status();
  return ParseServerConfig(*text, path.string());
}

absl::StatusOr<ServerSetup> MakeServerSetup(const v1::GroundingServerConfig& config) {
  ServerSetup setup;
  setup.server.listen = config.listen().empty() ? "0.0.0.0:50051" : config.listen();
  setup.pointing_proxy =
      config.pointing_proxy().empty() ? "127.0.0.1:50061" : config.pointing_proxy();
  ServerLimits& limits = setup.server.limits;
  // Each value checked in turn; the first error is returned.
  absl::Status status;
  auto count = [&](int64_t value, int64_t fallback, int64_t min, int64_t max, const char* field,
                   auto set) {
    if (!status.ok()) return;
    absl::StatusOr<int64_t> v = Count(value, fallback, min, max, field);
    if (v.ok()) set(*v);
    status.Update(v.status());
  };
  auto seconds = [&](double value, double fallback, const char* field, auto set) {
    if (!status.ok()) return;
    absl::StatusOr<absl::Duration> v = Seconds(value, fallback, field);
    if (v.ok()) set(*v);
    status.Update(v.status());
  };
  seconds(config.pointing_timeout_s(), 30, "pointing_timeout_s",
          [&](absl::Duration d) { limits.pointing_timeout = d; });
  count(config.max_pointing_in_flight(), 16, 1, 4096, "max_pointing_in_flight",
        [&](int64_t v) { setup.max_pointing_in_flight = static_cast<int>(v); });
  count(config.max_sessions(), 16, 1, 4096, "max_sessions",
        [&](int64_t v) { setup.server.store.max_sessions = static_cast<int>(v); });
  count(config.max_sessions_per_robot(), setup.server.store.max_sessions, 1, 4096,
        "max_sessions_per_robot",
        [&](int64_t v) { setup.server.store.max_sessions_per_robot = static_cast<int>(v); });
  seconds(config.session_ttl_s(), 600, "session_ttl_s",
          [&](absl::Duration d) { setup.server.store.session_ttl = d; });
  seconds(config.drain_timeout_s(), 30, "drain_timeout_s",
          [&](absl::Duration d) { setup.server.drain_timeout = d; });
  seconds(config.stream_idle_timeout_s(), 30, "stream_idle_timeout_s",
          [&](absl::Duration d) { setup.server.stream_idle_timeout = d; });
  count(config.max_frames(), 64, 1, 1000, "max_frames",
        [&](int64_t v) { limits.max_frames = static_cast<int>(v); });
  count(config.min_answered_views(), 1, 1, 1000, "min_answered_views",
        [&](int64_t v) { limits.min_answered_views = static_cast<int>(v); });
  count(config.rgb_rays_per_batch(), 4096, 1, 1 << 20, "rgb_rays_per_batch",
        [&](int64_t v) { limits.rgb_rays_per_batch = static_cast<int>(v); });
  count(config.max_image_width(), 1280, 16, 8192, "max_image_width",
        [&](int64_t v) { limits.max_image_width = static_cast<int>(v); });
  count(config.max_image_height(), 720, 16, 8192, "max_image_height",
        [&](int64_t v) { limits.max_image_height = static_cast<int>(v); });
  count(config.max_message_bytes(), 8 << 20, 1 << 16, 1 << 30, "max_message_bytes",
        [&](int64_t v) { setup.server.max_message_bytes = v; });
  count(config.max_prompt_chars(), 1000, 1, 100000, "max_prompt_chars",
        [&](int64_t v) { limits.max_prompt_chars = static_cast<int>(v); });
  count(config.max_voxels(), 25'000'000, 1000, 2'000'000'000, "max_voxels",
        [&](int64_t v) { limits.max_voxels = v; });
  SchedulingOptions& scheduling = setup.server.scheduling;
  // 0 (unset) keeps the scheduler's own default, which depends on the machine.
  count(config.cpu_workers(), 0, 0, 1024, "cpu_workers",
        [&](int64_t v) { scheduling.cpu_workers = static_cast<int>(v); });
  count(config.gpu_workers(), 2, 1, 64, "gpu_workers",
        [&](int64_t v) { scheduling.gpu_workers = static_cast<int>(v); });
  count(config.host_memory_budget_mb(), 0, 0, int64_t{1} << 30, "host_memory_budget_mb",
        [&](int64_t v) { scheduling.host_memory_budget_bytes = v << 20; });
  count(config.gpu_memory_budget_mb(), 0, 0, int64_t{1} << 30, "gpu_memory_budget_mb",
        [&](int64_t v) { scheduling.gpu_memory_budget_bytes = v << 20; });
  count(config.max_running_sessions(), 8, 1, 4096, "max_running_sessions",
        [&](int64_t v) { scheduling.max_running_sessions = static_cast<int>(v); });
  count(config.max_running_sessions_per_robot(), 2, 1, 4096, "max_running_sessions_per_robot",
        [&](int64_t v) { scheduling.max_running_sessions_per_robot = static_cast<int>(v); });
  count(config.max_priority(), 9, 1, 100, "max_priority",
        [&](int64_t v) { limits.max_priority = static_cast<int>(v); });
  if (!status.ok()) return status;
  absl::StatusOr<ComputeDevice> device =
      ParseComputeDevice(config.device().empty() ? "cpu" : config.device());
  if (!device.ok()) {
    return absl::InvalidArgumentError(absl::StrFormat("device: %s", device.status().message()));
  }
  limits.device = *device;
  if (!config.tokens_file().empty()) {
    absl::StatusOr<net::TokenTable> tokens = net::TokenTable::Load(config.tokens_file());
    if (!tokens.ok()) {
      return absl::Status(tokens.status().code(),
                          absl::StrFormat("tokens_file: %s", tokens.status().message()));
    }
    setup.server.tokens = std::make_shared<const net::TokenTable>(*std::move(tokens));
  }
  setup.server.tls = {config.tls_cert_file(), config.tls_key_file()};
  setup.server.metrics_listen = config.metrics_listen();
  setup.server.viewer_listen = config.viewer_listen();
  setup.server.viewer_allowed_hosts.assign(config.viewer_allowed_hosts().begin(),
                                           config.viewer_allowed_hosts().end());
  setup.server.session_dir = config.session_dir();
  setup.server.advertise_address = config.advertise_address();
  if (!setup.server.advertise_address.empty()) {
    absl::StatusOr<HostPort> address =
        ParseHostPort("advertise_address", setup.server.advertise_address);
    if (!address.ok()) return address.status();
  }
  setup.pointing_proxy_access.root_cert_file = config.pointing_proxy_root_cert_file();
  if (!config.pointing_proxy_token_file().empty()) {
    // A file, so that the token stays off the command line and out of the config.
    absl::StatusOr<std::string> token = ReadFileBytes(config.pointing_proxy_token_file());
    if (!token.ok()) {
      return absl::Status(token.status().code(), absl::StrFormat("pointing_proxy_token_file: %s",
                                                                 token.status().message()));
    }
    setup.pointing_proxy_access.token = std::string(absl::StripAsciiWhitespace(*token));
  }
  return setup;
}

}  // namespace p2a::server
