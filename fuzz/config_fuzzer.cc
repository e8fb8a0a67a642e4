// libFuzzer target: the config files of p2a-server (server/service/server_config.h) and p2a-proxy
// (pointing_proxy/proxy_config.h). Every input is parsed as each config. An accepted config must
// survive a JSON round trip, and the setup made from it must hold the limits the schemas and
// config code document (counts in range, durations positive and bounded, a backend made).
#include <google/protobuf/message.h>
#include <google/protobuf/util/field_comparator.h>
#include <google/protobuf/util/json_util.h>
#include <google/protobuf/util/message_differencer.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "absl/time/time.h"
#include "fuzz/fuzz_check.h"
#include "pointing_proxy/proxy_config.h"
#include "server/service/server_config.h"

namespace {

namespace v1 = point2act::v1;

bool InRange(int64_t value, int64_t min, int64_t max) { return value >= min && value <= max; }

bool PositiveAtMost(absl::Duration d, absl::Duration max) {
  return d > absl::ZeroDuration() && d <= max;
}

// Field by field, numbers by value, an unset field equal to its default: protobuf prints -0.0 as
// -0, which reads back as 0 and so unset, and both mean "the default" to the config code. A NaN
// equals a NaN (a seconds field may be "NaN" in JSON).
bool SameConfig(const google::protobuf::Message& a, const google::protobuf::Message& b) {
  google::protobuf::util::DefaultFieldComparator comparator;
  comparator.set_treat_nan_as_equal(true);
  google::protobuf::util::MessageDifferencer differencer;
  differencer.set_field_comparator(&comparator);
  differencer.set_message_field_comparison(google::protobuf::util::MessageDifferencer::EQUIVALENT);
  return differencer.Compare(a, b);
}

// The config written back as JSON (what a tool printing the effective config would write) must
// read back as the same config.
template <typename Config, typename Parse>
void CheckJsonRoundTrip(const Config& config, Parse parse) {
  std::string json;
  const auto printed = google::protobuf::util::MessageToJsonString(config, &json);
  P2A_FUZZ_CHECK(printed.ok(), printed.ToString());
  const absl::StatusOr<Config> again = parse(json, "round trip");
  P2A_FUZZ_CHECK(again.ok(), again.status().ToString() + " for " + json);
  P2A_FUZZ_CHECK(SameConfig(*again, config), json);
}

void CheckServerConfig(std::string_view json) {
  absl::StatusOr<v1::GroundingServerConfig> config = p2a::server::ParseServerConfig(json, "fuzz");
  if (!config.ok()) return;
  CheckJsonRoundTrip(*config, p2a::server::ParseServerConfig);
  // Files named in the config are read by MakeServerSetup: not this target's subject (and
  // /dev/zero would never end).
  config->clear_tokens_file();
  config->clear_pointing_proxy_token_file();
  const absl::StatusOr<p2a::server::ServerSetup> setup = p2a::server::MakeServerSetup(*config);
  if (!setup.ok()) {
    P2A_FUZZ_CHECK(setup.status().code() == absl::StatusCode::kInvalidArgument,
                   setup.status().ToString());
    return;
  }
  const p2a::server::GroundingServerOptions& server = setup->server;
  const p2a::server::ServerLimits& limits = server.limits;
  P2A_FUZZ_CHECK(!server.listen.empty() && !setup->pointing_proxy.empty(), "addresses");
  P2A_FUZZ_CHECK(PositiveAtMost(limits.pointing_timeout, absl::Hours(7 * 24)),
                 absl::FormatDuration(limits.pointing_timeout));
  P2A_FUZZ_CHECK(PositiveAtMost(server.store.session_ttl, absl::Hours(7 * 24)),
                 absl::FormatDuration(server.store.session_ttl));
  P2A_FUZZ_CHECK(PositiveAtMost(server.drain_timeout, absl::Hours(7 * 24)),
                 absl::FormatDuration(server.drain_timeout));
  P2A_FUZZ_CHECK(server.advertise_address.empty() || server.advertise_address.back() != ':',
                 server.advertise_address);
  P2A_FUZZ_CHECK(InRange(setup->max_pointing_in_flight, 1, 4096), "max_pointing_in_flight");
  P2A_FUZZ_CHECK(InRange(server.store.max_sessions, 1, 4096), "max_sessions");
  P2A_FUZZ_CHECK(InRange(server.store.max_sessions_per_robot, 1, 4096), "max_sessions_per_robot");
  P2A_FUZZ_CHECK(InRange(limits.max_frames, 1, 1000), "max_frames");
  P2A_FUZZ_CHECK(InRange(limits.min_answered_views, 1, 1000), "min_answered_views");
  P2A_FUZZ_CHECK(InRange(limits.rgb_rays_per_batch, 1, 1 << 20), "rgb_rays_per_batch");
  P2A_FUZZ_CHECK(InRange(limits.max_image_width, 16, 8192), "max_image_width");
  P2A_FUZZ_CHECK(InRange(limits.max_image_height, 16, 8192), "max_image_height");
  P2A_FUZZ_CHECK(InRange(server.max_message_bytes, 1 << 16, 1 << 30), "max_message_bytes");
  P2A_FUZZ_CHECK(InRange(limits.max_prompt_chars, 1, 100000), "max_prompt_chars");
  P2A_FUZZ_CHECK(InRange(limits.max_voxels, 1000, 2'000'000'000), "max_voxels");
  P2A_FUZZ_CHECK(InRange(limits.max_priority, 1, 100), "max_priority");
  const p2a::server::SchedulingOptions& scheduling = server.scheduling;
  P2A_FUZZ_CHECK(InRange(scheduling.cpu_workers, 0, 1024), "cpu_workers");
  P2A_FUZZ_CHECK(InRange(scheduling.gpu_workers, 1, 64), "gpu_workers");
  P2A_FUZZ_CHECK(InRange(scheduling.max_running_sessions, 1, 4096), "max_running_sessions");
  P2A_FUZZ_CHECK(InRange(scheduling.host_memory_budget_bytes, 0, int64_t{1} << 50),
                 "host_memory_budget_bytes");
  P2A_FUZZ_CHECK(InRange(scheduling.gpu_memory_budget_bytes, 0, int64_t{1} << 50),
                 "gpu_memory_budget_bytes");
}

void CheckProxyConfig(std::string_view json) {
  absl::StatusOr<v1::PointingProxyConfig> config = p2a::proxy::ParseProxyConfig(json, "fuzz");
  if (!config.ok()) return;
  CheckJsonRoundTrip(*config, p2a::proxy::ParseProxyConfig);
  config->clear_tokens_file();  // a file, read by MakeProxySetup (see CheckServerConfig)
  const absl::StatusOr<p2a::proxy::ProxySetup> setup = p2a::proxy::MakeProxySetup(*config);
  if (!setup.ok()) {
    P2A_FUZZ_CHECK(setup.status().code() == absl::StatusCode::kInvalidArgument,
                   setup.status().ToString());
    return;
  }
  const p2a::proxy::CoreOptions& core = setup->core;
  const p2a::proxy::ServerOptions& server = setup->server;
  for (const absl::Duration d : {core.timeout, core.backoff, core.max_backoff}) {
    P2A_FUZZ_CHECK(PositiveAtMost(d, absl::Hours(24)), absl::FormatDuration(d));
  }
  P2A_FUZZ_CHECK(core.backoff <= core.max_backoff, absl::FormatDuration(core.backoff));
  P2A_FUZZ_CHECK(InRange(core.retries, 0, 10), "retries");
  P2A_FUZZ_CHECK(InRange(core.max_concurrency_per_host, 1, 1024), "max_concurrency_per_host");
  P2A_FUZZ_CHECK(
      config->disable_cache() ? core.cache_entries == 0 : InRange(core.cache_entries, 1, 1 << 24),
      "cache_entries");
  P2A_FUZZ_CHECK(InRange(server.max_prompt_chars, 1, 1 << 20), "max_prompt_chars");
  P2A_FUZZ_CHECK(InRange(server.workers, 1, 4096), "workers");
  P2A_FUZZ_CHECK(InRange(server.max_queue, 1, 1 << 20), "max_queue");
  P2A_FUZZ_CHECK(InRange(server.max_image_bytes, 1, 1 << 30), "max_image_bytes");
  P2A_FUZZ_CHECK(!server.listen.empty(), "listen");
  P2A_FUZZ_CHECK(setup->backend != nullptr && !setup->backend->models().empty(), "backend");
  for (const p2a::proxy::ModelInfo& model : setup->backend->models()) {
    P2A_FUZZ_CHECK(!model.name.empty(), "model name");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view json(reinterpret_cast<const char*>(data), size);
  CheckServerConfig(json);
  CheckProxyConfig(json);
  return 0;
}
