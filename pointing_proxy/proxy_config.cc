#include "pointing_proxy/proxy_config.h"

#include <google/protobuf/util/json_util.h>

#include <cstdlib>

#include "absl/strings/str_format.h"
#include "common/io/image_codec.h"
#include "common/net/access.h"
#include "pointing_proxy/openai_backend.h"
#include "pointing_proxy/oracle_factory.h"

namespace p2a::proxy {
namespace {

namespace v1 = point2act::v1;

absl::StatusOr<absl::Duration> Seconds(double value, double fallback, std::string_view field) {
  if (value == 0) value = fallback;
  if (!(value > 0) || value > 86400) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %g s must be positive and at most a day", field, value));
  }
  // A positive value below the Duration's resolution would become a zero timeout, which fails
  // every MLLM call at once (fuzz/config_fuzzer's invariant).
  const absl::Duration duration = absl::Seconds(value);
  if (duration <= absl::ZeroDuration()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %g s is too short to measure (below a nanosecond)", field, value));
  }
  return duration;
}

absl::StatusOr<int> Count(int64_t value, int64_t fallback, int64_t min, int64_t max,
                          std::string_view field) {
  if (value == 0) value = fallback;
  if (value < min || value > max) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %d is outside [%d, %d]", field, value, min, max));
  }
  return static_cast<int>(value);
}

// A byte limit: unset (0) is `fallback`; otherwise in [1, max].
absl::StatusOr<int64_t> Bytes(int64_t value, int64_t fallback, int64_t max,
                              std::string_view field) {
  if (value == 0) value = fallback;
  if (value < 1 || value > max) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %d is outside [1, %d]", field, value, max));
  }
  return value;
}

absl::StatusOr<std::unique_ptr<PointingBackend>> MakeOpenAi(const v1::PointingProxyConfig& c) {
  if (c.models().empty()) {
    return absl::InvalidArgumentError(
        "models: the openai backend needs at least one model (--model and --base-url)");
  }
  std::vector<OpenAiModel> models;
  for (int i = 0; i < c.models_size(); ++i) {
    const v1::PointingModelConfig& m = c.models(i);
    OpenAiModel model;
    model.name = m.name();
    model.base_url = m.base_url();
    model.format = GuessPointFormat(m.name());
    if (!m.point_format().empty()) {
      absl::StatusOr<PointFormat> format = PointFormatFromName(m.point_format());
      if (!format.ok()) {
        return absl::InvalidArgumentError(
            absl::StrFormat("models[%d].point_format: %s", i, format.status().message()));
      }
      model.format = *format;
    }
    model.prompt_template =
        m.prompt_template().empty() ? DefaultPromptTemplate(model.format) : m.prompt_template();
    if (!m.api_key_env().empty()) {
      const char* key = std::getenv(m.api_key_env().c_str());
      if (key == nullptr || *key == '\0') {
        return absl::InvalidArgumentError(absl::StrFormat(
            "models[%d].api_key_env: environment variable %s is not set", i, m.api_key_env()));
      }
      model.api_key = key;
    }
    absl::StatusOr<int> max_tokens =
        Count(m.max_tokens(), 256, 1, 1 << 20, absl::StrFormat("models[%d].max_tokens", i));
    if (!max_tokens.ok()) return max_tokens.status();
    model.max_tokens = *max_tokens;
    if (m.max_image_side() < 0) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "models[%d].max_image_side: %d must not be negative", i, m.max_image_side()));
    }
    model.max_image_side = m.max_image_side();
    models.push_back(std::move(model));
  }
  OpenAiOptions options;
  absl::StatusOr<int64_t> reply_bytes =
      Bytes(c.max_reply_bytes(), options.max_reply_bytes, int64_t{1} << 32, "max_reply_bytes");
  if (!reply_bytes.ok()) return reply_bytes.status();
  options.max_reply_bytes = *reply_bytes;
  absl::StatusOr<std::unique_ptr<OpenAiBackend>> backend = OpenAiBackend::Create(models, options);
  if (!backend.ok()) return backend.status();
  return std::unique_ptr<PointingBackend>(*std::move(backend));
}

}  // namespace

absl::StatusOr<v1::PointingProxyConfig> ParseProxyConfig(std::string_view json,
                                                         std::string_view source) {
  v1::PointingProxyConfig config;
  const auto status = google::protobuf::util::JsonStringToMessage(json, &config);
  if (!status.ok()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: not a PointingProxyConfig: %s", source, status.ToString()));
  }
  return config;
}

absl::StatusOr<v1::PointingProxyConfig> ReadProxyConfigFile(const std::filesystem::path& path) {
  absl::StatusOr<std::string> text = ReadFileBytes(path);
  if (!text.ok()) return text.status();
  return ParseProxyConfig(*text, path.string());
}

absl::StatusOr<ProxySetup> MakeProxySetup(const v1::PointingProxyConfig& config) {
  ProxySetup setup;
  setup.server.listen = config.listen().empty() ? "0.0.0.0:50061" : config.listen();

  absl::StatusOr<absl::Duration> timeout = Seconds(config.timeout_s(), 30, "timeout_s");
  if (!timeout.ok()) return timeout.status();
  setup.core.timeout = *timeout;
  absl::StatusOr<absl::Duration> backoff = Seconds(config.backoff_s(), 0.2, "backoff_s");
  if (!backoff.ok()) return backoff.status();
  setup.core.backoff = *backoff;
  absl::StatusOr<absl::Duration> max_backoff = Seconds(config.max_backoff_s(), 5, "max_backoff_s");
  if (!max_backoff.ok()) return max_backoff.status();
  setup.core.max_backoff = *max_backoff;
  if (setup.core.backoff > setup.core.max_backoff) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "backoff_s: %g s is longer than max_backoff_s (%g s), the longest wait between attempts",
        absl::ToDoubleSeconds(setup.core.backoff), absl::ToDoubleSeconds(setup.core.max_backoff)));
  }
  setup.core.retries = config.has_retries() ? config.retries() : 2;
  if (setup.core.retries < 0 || setup.core.retries > 10) {
    return absl::InvalidArgumentError(
        absl::StrFormat("retries: %d is outside [0, 10]", setup.core.retries));
  }

  struct IntField {
    int64_t value, fallback, min, max;
    const char* name;
    int* out;
  };
  for (const IntField& f : {
           IntField{config.max_concurrency_per_host(), 4, 1, 1024, "max_concurrency_per_host",
                    &setup.core.max_concurrency_per_host},
           IntField{config.cache_entries(), 4096, 1, 1 << 24, "cache_entries",
                    &setup.core.cache_entries},
           IntField{config.max_prompt_chars(), 1000, 1, 1 << 20, "max_prompt_chars",
                    &setup.server.max_prompt_chars},
           IntField{config.workers(), 32, 1, 4096, "workers", &setup.server.workers},
           IntField{config.max_queue(), 256, 1, 1 << 20, "max_queue", &setup.server.max_queue},
       }) {
    absl::StatusOr<int> value = Count(f.value, f.fallback, f.min, f.max, f.name);
    if (!value.ok()) return value.status();
    *f.out = *value;
  }
  if (config.disable_cache()) setup.core.cache_entries = 0;
  // gRPC's message size is an int: leave room for the rest of the request.
  const int64_t image_bytes = config.max_image_bytes() == 0 ? 20 << 20 : config.max_image_bytes();
  if (image_bytes < 1 || image_bytes > (1 << 30)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("max_image_bytes: %d is outside [1, %d]", image_bytes, 1 << 30));
  }
  setup.server.max_image_bytes = image_bytes;
  absl::StatusOr<int64_t> decoded_bytes = Bytes(config.max_decoded_image_bytes(), kMaxDecodedBytes,
                                                int64_t{1} << 32, "max_decoded_image_bytes");
  if (!decoded_bytes.ok()) return decoded_bytes.status();
  setup.server.max_decoded_image_bytes = *decoded_bytes;
  if (!config.tokens_file().empty()) {
    absl::StatusOr<net::TokenTable> tokens = net::TokenTable::Load(config.tokens_file());
    if (!tokens.ok()) {
      return absl::Status(tokens.status().code(),
                          absl::StrFormat("tokens_file: %s", tokens.status().message()));
    }
    setup.server.tokens = std::make_shared<const net::TokenTable>(*std::move(tokens));
  }
  setup.server.tls = {config.tls_cert_file(), config.tls_key_file()};

  const std::string backend = config.backend().empty() ? "oracle" : config.backend();
  absl::StatusOr<std::unique_ptr<PointingBackend>> made =
      backend == "oracle"   ? MakeOracleBackend(config.oracle())
      : backend == "openai" ? MakeOpenAi(config)
                            : absl::InvalidArgumentError(absl::StrFormat(
                                  "backend: must be oracle or openai, got \"%s\"", backend));
  if (!made.ok()) return made.status();
  setup.backend = *std::move(made);
  return setup;
}

}  // namespace p2a::proxy
