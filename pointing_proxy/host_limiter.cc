#include "pointing_proxy/host_limiter.h"

#include <algorithm>

#include "absl/strings/str_format.h"

namespace p2a::proxy {

HostLimiter::HostLimiter(int max_per_host) : max_per_host_(std::max(1, max_per_host)) {}

absl::Status HostLimiter::Acquire(const std::string& host, absl::Time deadline) {
  absl::MutexLock lock(&mu_);
  hosts_.try_emplace(host);
  auto free = [this, &host]() ABSL_SHARED_LOCKS_REQUIRED(mu_) {
    return hosts_.at(host).in_flight < max_per_host_;
  };
  if (!mu_.AwaitWithDeadline(absl::Condition(&free), deadline)) {
    return absl::DeadlineExceededError(
        absl::StrFormat("waited past the deadline for one of the %d call slots of MLLM host %s",
                        max_per_host_, host));
  }
  Host& slot = hosts_.at(host);
  ++slot.in_flight;
  slot.peak = std::max(slot.peak, slot.in_flight);
  return absl::OkStatus();
}

void HostLimiter::Release(const std::string& host) {
  absl::MutexLock lock(&mu_);
  --hosts_.at(host).in_flight;
}

int HostLimiter::in_flight(const std::string& host) const {
  absl::MutexLock lock(&mu_);
  const auto it = hosts_.find(host);
  return it == hosts_.end() ? 0 : it->second.in_flight;
}

int HostLimiter::peak(const std::string& host) const {
  absl::MutexLock lock(&mu_);
  const auto it = hosts_.find(host);
  return it == hosts_.end() ? 0 : it->second.peak;
}

}  // namespace p2a::proxy
