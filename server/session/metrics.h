// The grounding server's metrics in Prometheus' text exposition format (version 0.0.4), read
// from the events the sessions emit, so they count what clients were told. Thread-safe.
#pragma once

#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "common/util/host_port.h"
#include "point2act/v1/grounding.pb.h"
#include "server/scheduler/scheduler.h"

namespace p2a::server {

// metrics_listen's address: "host:port", or a port alone ("9090", ":9090") on loopback
// (127.0.0.1), since the endpoint has no token of its own. INVALID_ARGUMENT naming
// metrics_listen and the text otherwise.
absl::StatusOr<HostPort> MetricsListenAddress(std::string_view listen);

// Whether a bare host (HostPort::BareHost) reaches this machine only: localhost, 127.0.0.0/8,
// ::1.
bool IsLoopbackHost(std::string_view host);

class ServerMetrics {
 public:
  // Counts one event of a session: frames accepted, frame errors, MLLM answers, results (and
  // their stage timings), fatal errors.
  void Observe(const point2act::v1::GroundEvent& event);
  void SessionStarted();

  // The values that are read at scrape time rather than counted.
  struct Gauges {
    std::map<std::string, int> sessions_by_state;  // "capturing", "done", ...
    int pointing_in_flight = 0;
    int pointing_waiting = 0;
    // Per CUDA device: used and total bytes; empty without CUDA.
    std::vector<std::pair<size_t, size_t>> gpu_memory;
    // The scheduler's devices: running sessions, tasks waiting and running, memory held.
    std::vector<Scheduler::DeviceLoad> devices;
  };
  std::string Render(const Gauges& gauges) const;

  // Upper bounds of the latency histograms' buckets, seconds.
  static const std::vector<double>& Buckets();

 private:
  struct Histogram {
    std::vector<uint64_t> counts;  // per bucket, not cumulative; the last is +Inf
    double sum = 0;
    uint64_t count = 0;
  };
  void Record(Histogram& h, double seconds) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  mutable absl::Mutex mu_;
  uint64_t sessions_started_ ABSL_GUARDED_BY(mu_) = 0;
  std::map<std::string, uint64_t> sessions_ended_ ABSL_GUARDED_BY(mu_);  // by outcome
  uint64_t frames_accepted_ ABSL_GUARDED_BY(mu_) = 0;
  uint64_t frame_errors_ ABSL_GUARDED_BY(mu_) = 0;
  uint64_t mllm_answers_ ABSL_GUARDED_BY(mu_) = 0;
  Histogram mllm_latency_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, Histogram> stage_seconds_ ABSL_GUARDED_BY(mu_);
};

}  // namespace p2a::server
