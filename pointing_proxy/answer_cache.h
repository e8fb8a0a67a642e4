// The proxy's cache of MLLM answers, keyed by the SHA-256 of the image bytes and everything else
// that shapes the answer (model, prompt, and the view and scene the oracle reads). Least recently
// used entries go first. Thread-safe.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <list>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/synchronization/mutex.h"
#include "pointing_proxy/pointing_backend.h"

namespace p2a::proxy {

struct CachedAnswer {
  std::vector<Eigen::Vector2d> points;
  std::string raw_text;
  double latency_s = 0;  // of the call that filled the entry
};

// The key of a query: hex SHA-256 of the image, then the other fields verbatim.
std::string CacheKey(const PointingQuery& query);

class AnswerCache {
 public:
  explicit AnswerCache(int capacity);  // capacity <= 0: nothing is kept

  std::optional<CachedAnswer> Find(const std::string& key);
  void Insert(const std::string& key, CachedAnswer answer);

  int64_t hits() const;
  int64_t misses() const;
  int size() const;

 private:
  using Entry = std::pair<std::string, CachedAnswer>;
  const int capacity_;
  mutable absl::Mutex mu_;
  std::list<Entry> entries_ ABSL_GUARDED_BY(mu_);  // most recently used first
  absl::flat_hash_map<std::string, std::list<Entry>::iterator> index_ ABSL_GUARDED_BY(mu_);
  int64_t hits_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t misses_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace p2a::proxy
