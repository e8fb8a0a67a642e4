// A limit on MLLM calls in flight at once per host: a pointing MLLM on one GPU serves a few
// requests well and queues or fails the rest, so the proxy keeps the rest waiting itself, where
// their deadlines are known. Thread-safe.
#pragma once

#include <string>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace p2a::proxy {

class HostLimiter {
 public:
  explicit HostLimiter(int max_per_host);

  // Waits for a free slot on `host` until `deadline` (DEADLINE_EXCEEDED). Pair with Release.
  absl::Status Acquire(const std::string& host, absl::Time deadline);
  void Release(const std::string& host);

  int in_flight(const std::string& host) const;
  // The most calls that were ever in flight at once on `host`.
  int peak(const std::string& host) const;

 private:
  struct Host {
    int in_flight = 0;
    int peak = 0;
  };
  const int max_per_host_;
  mutable absl::Mutex mu_;
  absl::flat_hash_map<std::string, Host> hosts_ ABSL_GUARDED_BY(mu_);
};

}  // namespace p2a::proxy
