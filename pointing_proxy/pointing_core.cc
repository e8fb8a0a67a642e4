#include "pointing_proxy/pointing_core.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/util/utf8.h"

namespace p2a::proxy {
namespace {

bool Retryable(absl::StatusCode code) {
  return code == absl::StatusCode::kUnavailable || code == absl::StatusCode::kResourceExhausted ||
         code == absl::StatusCode::kDeadlineExceeded;
}

absl::Status WithContext(const absl::Status& status, const ModelInfo& model, int attempt,
                         int attempts) {
  return absl::Status(
      status.code(), absl::StrFormat("model %s at %s, attempt %d of %d: %s", model.name, model.host,
                                     attempt, attempts, SanitizeUtf8(status.message())));
}

// The end of the longest prefix of `text` (valid UTF-8) within max_bytes that ends between
// characters.
size_t CharBoundary(std::string_view text, size_t max_bytes) {
  if (text.size() <= max_bytes) return text.size();
  size_t cut = max_bytes;
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;
  return cut;
}

}  // namespace

std::string SafeText(absl::string_view text, size_t max_bytes) {
  // Three bytes more finish the last character kept, without sanitising all of a long text.
  const size_t take = max_bytes >= text.size() ? text.size() : std::min(text.size(), max_bytes + 3);
  std::string safe = SanitizeUtf8(text.substr(0, take));
  if (text.size() <= max_bytes && safe.size() <= max_bytes) return safe;
  safe.resize(CharBoundary(safe, max_bytes));
  return safe + "...";
}

PointingCore::PointingCore(std::unique_ptr<PointingBackend> backend, const CoreOptions& options)
    : backend_(std::move(backend)),
      options_(options),
      cache_(options.cache_entries),
      limiter_(options.max_concurrency_per_host) {}

absl::StatusOr<const ModelInfo*> PointingCore::ResolveModel(const std::string& name) const {
  const std::vector<ModelInfo>& models = backend_->models();
  if (name.empty()) return &models.front();
  for (const ModelInfo& m : models) {
    if (m.name == name) return &m;
  }
  std::vector<std::string> names;
  for (const ModelInfo& m : models) names.push_back(m.name);
  return absl::InvalidArgumentError(absl::StrFormat("model: \"%s\" is not served here; models: %s",
                                                    name, absl::StrJoin(names, ", ")));
}

absl::StatusOr<PointResult> PointingCore::Point(const PointingQuery& query, absl::Time deadline,
                                                bool skip_cache) {
  absl::StatusOr<const ModelInfo*> model = ResolveModel(query.model);
  if (!model.ok()) return model.status();
  if (absl::Status s = backend_->Check(query); !s.ok()) return s;

  const std::string key = CacheKey(query);
  if (!skip_cache) {
    if (std::optional<CachedAnswer> hit = cache_.Find(key)) {
      return PointResult{std::move(hit->points), std::move(hit->raw_text), hit->latency_s,
                         /*cached=*/true,        (*model)->name,           /*attempts=*/0};
    }
  }

  const int attempts = 1 + std::max(0, options_.retries);
  absl::Duration backoff = options_.backoff;
  absl::Status last;
  for (int attempt = 1; attempt <= attempts; ++attempt) {
    if (absl::Status s = limiter_.Acquire((*model)->host, deadline); !s.ok()) {
      return WithContext(s, **model, attempt, attempts);
    }
    const absl::Time start = absl::Now();
    absl::StatusOr<std::string> text =
        backend_->Ask(query, std::min(deadline, start + options_.timeout));
    // The answer goes into PointResponse.raw_text, a proto `string`.
    if (text.ok()) *text = SanitizeUtf8(*text);
    const double latency_s = absl::ToDoubleSeconds(absl::Now() - start);
    limiter_.Release((*model)->host);

    if (text.ok()) {
      absl::StatusOr<std::vector<Eigen::Vector2d>> points =
          ParsePoints(*text, (*model)->format, backend_->ModelImageSize(query));
      if (!points.ok()) {
        return absl::InternalError(absl::StrFormat(
            "model %s answered in a way that is not its %s point format: %s", (*model)->name,
            PointFormatName((*model)->format), points.status().message()));
      }
      cache_.Insert(key, CachedAnswer{*points, *text, latency_s});
      return PointResult{std::move(*points), std::move(*text), latency_s,
                         /*cached=*/false,   (*model)->name,   attempt};
    }
    last = WithContext(text.status(), **model, attempt, attempts);
    if (!Retryable(text.status().code()) || attempt == attempts) break;
    if (absl::Now() + backoff >= deadline) break;  // no time left for another try
    absl::SleepFor(backoff);
    backoff = std::min(2 * backoff, options_.max_backoff);
  }
  return last;
}

}  // namespace p2a::proxy
