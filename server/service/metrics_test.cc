// The Prometheus metrics: counts and histograms from sessions' events, and the endpoint of a live
// server after a grounded session.
#include "server/session/metrics.h"

#include <gtest/gtest.h>

#include "absl/strings/match.h"
#include "common/geometry/scan_planner.h"
#include "server/testing/loopback_stack.h"
// Last: it pulls <resolv.h>, whose _res macro breaks Eigen headers included after it.
#include <httplib.h>

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

TEST(ServerMetricsTest, CountsEventsAndBucketsLatencies) {
  ServerMetrics metrics;
  metrics.SessionStarted();
  v1::GroundEvent accepted;
  accepted.mutable_frame_accepted()->set_frame_index(0);
  metrics.Observe(accepted);
  metrics.Observe(accepted);
  v1::GroundEvent points;
  points.mutable_points()->set_mllm_latency_s(1.5);
  metrics.Observe(points);
  v1::GroundEvent refused;
  refused.mutable_error()->set_fatal(false);
  metrics.Observe(refused);
  v1::GroundEvent result;
  v1::StageTiming* fusion = result.mutable_result()->add_timings();
  fusion->set_stage("fusion");
  fusion->set_duration_s(0.3);
  metrics.Observe(result);

  ServerMetrics::Gauges gauges;
  gauges.sessions_by_state["done"] = 1;
  gauges.pointing_waiting = 3;
  gauges.gpu_memory = {{1000, 8000}};
  const std::string text = metrics.Render(gauges);
  for (const char* line : {
           "p2a_sessions{state=\"done\"} 1\n",
           "p2a_sessions_started_total 1\n",
           "p2a_sessions_ended_total{outcome=\"done\"} 1\n",
           "p2a_sessions_ended_total{outcome=\"failed\"} 0\n",
           "p2a_frames_accepted_total 2\n",
           "p2a_frame_errors_total 1\n",
           "p2a_pointing_waiting 3\n",
           "p2a_mllm_answers_total 1\n",
           // 1.5 s lies above the 1 s bucket and within 2.5 s; buckets are cumulative.
           "p2a_mllm_latency_seconds_bucket{le=\"1\"} 0\n",
           "p2a_mllm_latency_seconds_bucket{le=\"2.5\"} 1\n",
           "p2a_mllm_latency_seconds_bucket{le=\"+Inf\"} 1\n",
           "p2a_mllm_latency_seconds_count 1\n",
           "p2a_stage_seconds_bucket{stage=\"fusion\",le=\"0.25\"} 0\n",
           "p2a_stage_seconds_bucket{stage=\"fusion\",le=\"0.5\"} 1\n",
           "p2a_stage_seconds_sum{stage=\"fusion\"} 0.300000\n",
           "p2a_gpu_memory_used_bytes{device=\"0\"} 1000\n",
           "p2a_gpu_memory_total_bytes{device=\"0\"} 8000\n",
           "# TYPE p2a_stage_seconds histogram\n",
       }) {
    EXPECT_TRUE(absl::StrContains(text, line)) << line << "\nin:\n" << text;
  }
}

// The endpoint has no token of its own: a port alone stays on this machine.
TEST(MetricsListenTest, APortAloneIsOnLoopback) {
  for (const char* listen : {"9090", ":9090"}) {
    const absl::StatusOr<HostPort> address = MetricsListenAddress(listen);
    ASSERT_TRUE(address.ok()) << address.status();
    EXPECT_EQ(address->host, "127.0.0.1") << listen;
    EXPECT_EQ(address->port, 9090);
  }
  EXPECT_EQ(MetricsListenAddress("0.0.0.0:9090")->host, "0.0.0.0");
  EXPECT_EQ(MetricsListenAddress("-1").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(MetricsListenAddress("host").status().code(), absl::StatusCode::kInvalidArgument);
  for (const char* host : {"127.0.0.1", "127.1.2.3", "::1", "localhost", "LocalHost"}) {
    EXPECT_TRUE(IsLoopbackHost(host)) << host;
  }
  for (const char* host : {"0.0.0.0", "", "::", "10.0.0.1", "128.0.0.1", "localhost.evil"}) {
    EXPECT_FALSE(IsLoopbackHost(host)) << host;
  }
}

TEST(ServerMetricsTest, TheEndpointOfALiveServerCountsAGroundedSession) {
  testing::LoopbackOptions options;
  options.oracle.latency_s = 0.02;
  options.plan_grasps = false;
  options.server.metrics_listen = "127.0.0.1:0";
  std::unique_ptr<testing::LoopbackStack> stack =
      testing::LoopbackStack::Start(std::move(options)).value();
  ASSERT_GT(stack->server().metrics_port(), 0);

  const sim::Scenario scenario = sim::LoadBuiltinScenario("office_supplies").value();
  const PinholeCamera camera = D435iColorCamera(320, 180).value();
  const std::vector<v1::Frame> frames = testing::ScanFrames(scenario, camera, 4);
  v1::SessionConfig config = testing::SimConfig(scenario, {scenario.prompts[0].text}, camera);
  config.mutable_options()->set_voxel_size_m(0.004);
  const testing::GroundRun run = testing::RunGround(stack->stub(), config, frames, {});
  ASSERT_TRUE(run.status.ok()) << run.status.error_message();

  httplib::Client http("127.0.0.1", stack->server().metrics_port());
  const httplib::Result response = http.Get("/metrics");
  ASSERT_TRUE(response) << httplib::to_string(response.error());
  EXPECT_EQ(response->status, 200);
  EXPECT_TRUE(absl::StartsWith(response->get_header_value("Content-Type"), "text/plain"));
  for (const char* line :
       {"p2a_sessions{state=\"done\"} 1\n", "p2a_sessions_started_total 1\n",
        "p2a_frames_accepted_total 4\n", "p2a_mllm_answers_total 4\n",
        "p2a_stage_seconds_count{stage=\"fusion\"} 1\n", "p2a_pointing_in_flight 0\n"}) {
    EXPECT_TRUE(absl::StrContains(response->body, line)) << line << "\nin:\n" << response->body;
  }
  EXPECT_EQ(http.Get("/nothing")->status, 404);
}

}  // namespace
}  // namespace p2a::server
