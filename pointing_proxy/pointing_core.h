// What the pointing proxy does with a checked question, the same for every backend: the cache,
// the per-host concurrency limit, a per-attempt timeout, retries with exponential backoff, and
// parsing the answer text in the model's point format.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"
#include "pointing_proxy/answer_cache.h"
#include "pointing_proxy/host_limiter.h"
#include "pointing_proxy/pointing_backend.h"

namespace p2a::proxy {

struct CoreOptions {
  absl::Duration timeout = absl::Seconds(30);  // per attempt
  int retries = 2;                             // attempts after the first
  absl::Duration backoff = absl::Milliseconds(200);
  absl::Duration max_backoff = absl::Seconds(5);
  int max_concurrency_per_host = 4;
  int cache_entries = 4096;  // 0: no cache
};

struct PointResult {
  std::vector<Eigen::Vector2d> points;  // normalised [0, 1]
  std::string raw_text;
  double latency_s = 0;
  bool cached = false;
  std::string model;
  int attempts = 0;
};

// `text` from outside the proxy (an MLLM host's reply, a backend's error) made fit for a proto
// `string` field and a status message: invalid UTF-8 replaced, at most `max_bytes` kept (cut
// between characters, then "...").
std::string SafeText(absl::string_view text, size_t max_bytes);

class PointingCore {
 public:
  PointingCore(std::unique_ptr<PointingBackend> backend, const CoreOptions& options);

  // The model called `name` (empty: the default), or INVALID_ARGUMENT naming the field "model".
  absl::StatusOr<const ModelInfo*> ResolveModel(const std::string& name) const;

  // Answers `query` (whose model is resolved) by `deadline`. Errors: the backend's check
  // (INVALID_ARGUMENT), DEADLINE_EXCEEDED, UNAVAILABLE or RESOURCE_EXHAUSTED after the retries,
  // the backend's final errors, and INTERNAL for an answer that does not parse.
  absl::StatusOr<PointResult> Point(const PointingQuery& query, absl::Time deadline,
                                    bool skip_cache);

  const PointingBackend& backend() const { return *backend_; }
  const AnswerCache& cache() const { return cache_; }
  const HostLimiter& limiter() const { return limiter_; }

 private:
  std::unique_ptr<PointingBackend> backend_;
  CoreOptions options_;
  AnswerCache cache_;
  HostLimiter limiter_;
};

}  // namespace p2a::proxy
