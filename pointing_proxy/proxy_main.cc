// p2a-proxy: the pointing proxy's server process (docs/PROXY.md lists every flag).
#include <cstdint>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "common/util/arg_parser.h"
#include "common/util/logging.h"
#include "common/util/stop_signals.h"
#include "pointing_proxy/proxy_config.h"
#include "pointing_proxy/proxy_server.h"

namespace p2a::proxy {
namespace {

namespace v1 = point2act::v1;

void AddFlags(ArgParser* p) {
  p->AddOption("config", "PointingProxyConfig JSON file; the flags below override it",
               std::nullopt);
  p->AddOption("listen", "address to serve on (default 0.0.0.0:50061)", std::nullopt);
  p->AddOption("backend",
               "oracle (simulated MLLM, default; where the simulated backends are built) or "
               "openai",
               std::nullopt);
  p->AddOption("model", "openai: the model name sent to the host (the first configured model)",
               std::nullopt);
  p->AddOption("base-url",
               "openai: the host, e.g. http://gpu1:8000 or http://gpu1:8000/v1 (either way POST "
               ".../v1/chat/completions)",
               std::nullopt);
  p->AddOption("point-format",
               "openai: molmo, molmo2, robopoint, gemini or qwen2.5-vl (default: from the name)",
               std::nullopt);
  p->AddOption("prompt-template", "openai: text sent with the image, {prompt} replaced",
               std::nullopt);
  p->AddOption("api-key-env", "openai: environment variable holding the API key", std::nullopt);
  p->AddOption("max-tokens", "openai: most tokens to generate (default 256)", std::nullopt);
  p->AddOption("max-image-side", "openai: shrink larger images to this many pixels (default 0: no)",
               std::nullopt);
  p->AddOption("max-reply-bytes",
               "openai: most bytes of one host reply read; longer ones are aborted (default "
               "8388608)",
               std::nullopt);
  p->AddOption("oracle-preset", "oracle: easy, default or hard", std::nullopt);
  p->AddOption("oracle-seed", "oracle: seed of its error model (default 0)", std::nullopt);
  p->AddOption("oracle-latency", "oracle: seconds per answer (default: the preset's, 1.5)",
               std::nullopt);
  p->AddOption("oracle-table-seed",
               "oracle: the scenes' tables at a random height and tilt, seeded N, as the "
               "simulated robot's scenes (default: as in the scene files)",
               std::nullopt);
  p->AddOption("timeout", "seconds one MLLM call may take (default 30)", std::nullopt);
  p->AddOption("retries", "further attempts after a failed call (default 2)", std::nullopt);
  p->AddOption("backoff", "seconds before the first retry, doubling (default 0.2)", std::nullopt);
  p->AddOption("max-backoff", "longest wait between attempts, seconds (default 5)", std::nullopt);
  p->AddOption("max-concurrency", "MLLM calls in flight per host (default 4)", std::nullopt);
  p->AddOption("cache-entries", "answers kept in the cache (default 4096)", std::nullopt);
  p->AddFlag("no-cache", "ask the MLLM every time");
  p->AddOption("max-prompt-chars", "longest prompt accepted (default 1000)", std::nullopt);
  p->AddOption("max-image-bytes", "largest encoded image accepted (default 20971520)",
               std::nullopt);
  p->AddOption("max-decoded-image-bytes",
               "most bytes one image may take decoded, read from its header before decoding "
               "(default 67108864)",
               std::nullopt);
  p->AddOption("workers", "requests served at once (default 32)", std::nullopt);
  p->AddOption("max-queue", "requests waiting for a worker before RESOURCE_EXHAUSTED (default 256)",
               std::nullopt);
  p->AddOption("tokens",
               "client tokens file, \"<client_id> <token>\" per line: every call must "
               "carry one",
               std::nullopt);
  p->AddOption("tls-cert", "PEM certificate chain: serve TLS (with --tls-key)", std::nullopt);
  p->AddOption("tls-key", "PEM private key of --tls-cert", std::nullopt);
}

// The config file (if any) with the flags given applied over it.
absl::StatusOr<v1::PointingProxyConfig> ConfigFromFlags(const ArgParser& p) {
  v1::PointingProxyConfig config;
  if (std::optional<std::string> path = p.option("config")) {
    absl::StatusOr<v1::PointingProxyConfig> read = ReadProxyConfigFile(*path);
    if (!read.ok()) return read.status();
    config = *std::move(read);
  }
  auto text = [&p](const char* flag, auto setter) {
    if (std::optional<std::string> v = p.option(flag)) setter(*v);
  };
  absl::Status status;
  auto integer = [&](const char* flag, auto setter) {
    if (!status.ok() || !p.option(flag)) return;
    absl::StatusOr<int> v = p.IntOption(flag);
    if (v.ok()) setter(*v);
    status.Update(v.status());
  };
  // Byte counts may pass 2^31.
  auto integer64 = [&](const char* flag, auto setter) {
    if (!status.ok() || !p.option(flag)) return;
    int64_t v = 0;
    if (absl::SimpleAtoi(*p.option(flag), &v)) {
      setter(v);
    } else {
      status = absl::InvalidArgumentError(
          absl::StrFormat("--%s must be an integer, got '%s'", flag, *p.option(flag)));
    }
  };
  auto real = [&](const char* flag, auto setter) {
    if (!status.ok() || !p.option(flag)) return;
    absl::StatusOr<double> v = p.DoubleOption(flag);
    if (v.ok()) setter(*v);
    status.Update(v.status());
  };
  // Model flags edit the first model, made if the file has none.
  auto model = [&config] {
    return config.models().empty() ? config.add_models() : config.mutable_models(0);
  };
  text("listen", [&](const std::string& v) { config.set_listen(v); });
  text("backend", [&](const std::string& v) { config.set_backend(v); });
  text("model", [&](const std::string& v) { model()->set_name(v); });
  text("base-url", [&](const std::string& v) { model()->set_base_url(v); });
  text("point-format", [&](const std::string& v) { model()->set_point_format(v); });
  text("prompt-template", [&](const std::string& v) { model()->set_prompt_template(v); });
  text("api-key-env", [&](const std::string& v) { model()->set_api_key_env(v); });
  integer("max-tokens", [&](int v) { model()->set_max_tokens(v); });
  integer("max-image-side", [&](int v) { model()->set_max_image_side(v); });
  text("oracle-preset", [&](const std::string& v) { config.mutable_oracle()->set_preset(v); });
  integer("oracle-seed", [&](int v) { config.mutable_oracle()->set_seed(v); });
  real("oracle-latency", [&](double v) { config.mutable_oracle()->set_latency_s(v); });
  integer("oracle-table-seed", [&](int v) {
    config.mutable_oracle()->set_randomize_table(true);
    config.mutable_oracle()->set_table_seed(v);
  });
  real("timeout", [&](double v) { config.set_timeout_s(v); });
  integer("retries", [&](int v) { config.set_retries(v); });
  real("backoff", [&](double v) { config.set_backoff_s(v); });
  real("max-backoff", [&](double v) { config.set_max_backoff_s(v); });
  integer("max-concurrency", [&](int v) { config.set_max_concurrency_per_host(v); });
  integer("cache-entries", [&](int v) { config.set_cache_entries(v); });
  if (p.flag("no-cache")) config.set_disable_cache(true);
  integer("max-prompt-chars", [&](int v) { config.set_max_prompt_chars(v); });
  integer("max-image-bytes", [&](int v) { config.set_max_image_bytes(v); });
  integer64("max-reply-bytes", [&](int64_t v) { config.set_max_reply_bytes(v); });
  integer64("max-decoded-image-bytes", [&](int64_t v) { config.set_max_decoded_image_bytes(v); });
  integer("workers", [&](int v) { config.set_workers(v); });
  integer("max-queue", [&](int v) { config.set_max_queue(v); });
  text("tokens", [&](const std::string& v) { config.set_tokens_file(v); });
  text("tls-cert", [&](const std::string& v) { config.set_tls_cert_file(v); });
  text("tls-key", [&](const std::string& v) { config.set_tls_key_file(v); });
  if (!status.ok()) return status;
  return config;
}

int Main(int argc, char** argv) {
  ArgParser parser("p2a-proxy [options]",
                   "Serves point2act.v1.Pointing: asks a pointing MLLM (an OpenAI-compatible host, "
                   "or the simulated oracle) where a prompt's target is in an image.");
  AddFlags(&parser);
  int code;
  if (!parser.ParseOrExit(std::vector<std::string>(argv + 1, argv + argc), &code)) return code;
  InitLogging();
  BlockStopSignals();

  absl::StatusOr<v1::PointingProxyConfig> config = ConfigFromFlags(parser);
  if (!config.ok()) return FailWith(config.status());
  absl::StatusOr<ProxySetup> setup = MakeProxySetup(*config);
  if (!setup.ok()) return FailWith(setup.status());

  const std::string backend(setup->backend->name());
  const std::string default_model = setup->backend->models().front().name;
  absl::StatusOr<std::unique_ptr<ProxyServer>> server = ProxyServer::Start(
      setup->server, std::make_unique<PointingCore>(std::move(setup->backend), setup->core));
  if (!server.ok()) return FailWith(server.status());
  spdlog::info("p2a-proxy serving point2act.v1.Pointing on port {} ({} backend, model {})",
               (*server)->port(), backend, default_model);

  std::thread stopper = OnStopSignal([&server] { (*server)->Shutdown(); });
  (*server)->Wait();
  stopper.join();
  return 0;
}

}  // namespace
}  // namespace p2a::proxy

int main(int argc, char** argv) { return p2a::proxy::Main(argc, argv); }
