#include "server/session/metrics.h"

#include <arpa/inet.h>

#include <algorithm>
#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

// Stage names are the server's own; anything else would not be a valid label value.
std::string Label(const std::string& value) {
  std::string out;
  for (char c : value) {
    if (c == '"' || c == '\\') out += '\\';
    out += c == '\n' ? ' ' : c;
  }
  return out;
}

}  // namespace

absl::StatusOr<HostPort> MetricsListenAddress(std::string_view listen) {
  const std::string text(listen);
  int port = 0;
  if (absl::SimpleAtoi(text, &port) && !text.empty() && absl::ascii_isdigit(text[0])) {
    return ParseHostPort("metrics_listen", absl::StrCat("127.0.0.1:", text));
  }
  absl::StatusOr<HostPort> address = ParseHostPort("metrics_listen", listen);
  if (address.ok() && address->host.empty()) address->host = "127.0.0.1";
  return address;
}

bool IsLoopbackHost(std::string_view host) {
  const std::string text(host);
  in_addr v4;
  in6_addr v6;
  if (inet_pton(AF_INET, text.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  if (inet_pton(AF_INET6, text.c_str(), &v6) == 1) return IN6_IS_ADDR_LOOPBACK(&v6);
  return absl::AsciiStrToLower(text) == "localhost";
}

const std::vector<double>& ServerMetrics::Buckets() {
  static const std::vector<double> buckets = {0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5,
                                              1,     2.5,  5,     10,   30,  60};
  return buckets;
}

void ServerMetrics::Record(Histogram& h, double seconds) {
  if (h.counts.empty()) h.counts.assign(Buckets().size() + 1, 0);
  const auto bucket = std::lower_bound(Buckets().begin(), Buckets().end(), seconds);
  ++h.counts[bucket - Buckets().begin()];
  h.sum += seconds;
  ++h.count;
}

void ServerMetrics::SessionStarted() {
  absl::MutexLock lock(&mu_);
  ++sessions_started_;
}

void ServerMetrics::Observe(const v1::GroundEvent& event) {
  absl::MutexLock lock(&mu_);
  switch (event.event_case()) {
    case v1::GroundEvent::kFrameAccepted:
      ++frames_accepted_;
      break;
    case v1::GroundEvent::kPoints:
      ++mllm_answers_;
      Record(mllm_latency_, event.points().mllm_latency_s());
      break;
    case v1::GroundEvent::kResult:
      ++sessions_ended_["done"];
      for (const v1::StageTiming& t : event.result().timings()) {
        Record(stage_seconds_[t.stage()], t.duration_s());
      }
      break;
    case v1::GroundEvent::kError:
      if (event.error().fatal()) {
        ++sessions_ended_[event.error().code() == 1 ? "cancelled" : "failed"];
      } else {
        ++frame_errors_;
      }
      break;
    default:
      break;
  }
}

std::string ServerMetrics::Render(const Gauges& gauges) const {
  std::string out;
  auto header = [&](const char* name, const char* type, const char* help) {
    absl::StrAppendFormat(&out, "# HELP %s %s\n# TYPE %s %s\n", name, help, name, type);
  };
  auto histogram = [&](const std::string& name, const std::string& labels, const Histogram& h) {
    uint64_t cumulative = 0;
    const std::string sep = labels.empty() ? "" : ",";
    for (size_t i = 0; i <= Buckets().size(); ++i) {
      cumulative += h.counts.empty() ? 0 : h.counts[i];
      const std::string le = i < Buckets().size() ? absl::StrFormat("%g", Buckets()[i]) : "+Inf";
      absl::StrAppendFormat(&out, "%s_bucket{%s%sle=\"%s\"} %d\n", name, labels, sep, le,
                            cumulative);
    }
    const std::string braces = labels.empty() ? "" : "{" + labels + "}";
    absl::StrAppendFormat(&out, "%s_sum%s %.6f\n%s_count%s %d\n", name, braces, h.sum, name, braces,
                          h.count);
  };

  absl::MutexLock lock(&mu_);
  header("p2a_sessions", "gauge", "Sessions kept by the server, by state.");
  for (const auto& [state, n] : gauges.sessions_by_state) {
    absl::StrAppendFormat(&out, "p2a_sessions{state=\"%s\"} %d\n", Label(state), n);
  }
  header("p2a_sessions_started_total", "counter", "Sessions opened.");
  absl::StrAppendFormat(&out, "p2a_sessions_started_total %d\n", sessions_started_);
  header("p2a_sessions_ended_total", "counter", "Sessions ended, by outcome.");
  for (const char* outcome : {"done", "failed", "cancelled"}) {
    const auto it = sessions_ended_.find(outcome);
    absl::StrAppendFormat(&out, "p2a_sessions_ended_total{outcome=\"%s\"} %d\n", outcome,
                          it == sessions_ended_.end() ? 0 : it->second);
  }
  header("p2a_frames_accepted_total", "counter", "Frames accepted into sessions.");
  absl::StrAppendFormat(&out, "p2a_frames_accepted_total %d\n", frames_accepted_);
  header("p2a_frame_errors_total", "counter",
         "Non-fatal errors: refused frames and failed MLLM calls.");
  absl::StrAppendFormat(&out, "p2a_frame_errors_total %d\n", frame_errors_);
  header("p2a_pointing_in_flight", "gauge", "MLLM questions in flight to the pointing proxy.");
  absl::StrAppendFormat(&out, "p2a_pointing_in_flight %d\n", gauges.pointing_in_flight);
  header("p2a_pointing_waiting", "gauge", "MLLM questions waiting for a slot (the queue).");
  absl::StrAppendFormat(&out, "p2a_pointing_waiting %d\n", gauges.pointing_waiting);
  header("p2a_mllm_answers_total", "counter", "MLLM answers received.");
  absl::StrAppendFormat(&out, "p2a_mllm_answers_total %d\n", mllm_answers_);
  header("p2a_mllm_latency_seconds", "histogram", "Latency of the MLLM's answers.");
  histogram("p2a_mllm_latency_seconds", "", mllm_latency_);
  header("p2a_stage_seconds", "histogram", "Duration of each pipeline stage of done sessions.");
  for (const auto& [stage, h] : stage_seconds_) {
    histogram("p2a_stage_seconds", absl::StrFormat("stage=\"%s\"", Label(stage)), h);
  }
  using Load = Scheduler::DeviceLoad;
  const struct {
    const char* name;
    const char* help;
    int64_t (*value)(const Load&);
  } device_gauges[] = {
      {"p2a_scheduler_sessions", "Sessions admitted to each device and still running.",
       [](const Load& d) -> int64_t { return d.sessions; }},
      {"p2a_scheduler_queued_tasks", "Session tasks waiting for a worker of each device.",
       [](const Load& d) -> int64_t { return d.queued_tasks; }},
      {"p2a_scheduler_running_tasks", "Session tasks running on each device's workers.",
       [](const Load& d) -> int64_t { return d.running_tasks; }},
      {"p2a_scheduler_memory_bytes",
       "Memory budgeted to the sessions of each device, running and kept.",
       [](const Load& d) { return d.memory_bytes; }},
      {"p2a_scheduler_kept_memory_bytes",
       "Of it, memory held by finished sessions kept with their fields.",
       [](const Load& d) { return d.kept_bytes; }},
      {"p2a_scheduler_memory_budget_bytes", "Each device's memory budget for sessions.",
       [](const Load& d) { return d.memory_budget_bytes; }},
  };
  for (const auto& g : device_gauges) {
    header(g.name, "gauge", g.help);
    for (const Load& d : gauges.devices) {
      absl::StrAppendFormat(&out, "%s{device=\"%s\"} %d\n", g.name, Label(d.name), g.value(d));
    }
  }
  if (!gauges.gpu_memory.empty()) {
    header("p2a_gpu_memory_used_bytes", "gauge", "Memory in use on each CUDA device.");
    for (size_t d = 0; d < gauges.gpu_memory.size(); ++d) {
      absl::StrAppendFormat(&out, "p2a_gpu_memory_used_bytes{device=\"%d\"} %d\n", d,
                            gauges.gpu_memory[d].first);
    }
    header("p2a_gpu_memory_total_bytes", "gauge", "Memory of each CUDA device.");
    for (size_t d = 0; d < gauges.gpu_memory.size(); ++d) {
      absl::StrAppendFormat(&out, "p2a_gpu_memory_total_bytes{device=\"%d\"} %d\n", d,
                            gauges.gpu_memory[d].second);
    }
  }
  return out;
}

}  // namespace p2a::server
