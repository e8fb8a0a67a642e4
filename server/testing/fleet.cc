#include "server/testing/fleet.h"

#include <chrono>
#include <thread>

#include "absl/strings/str_format.h"
#include "absl/synchronization/blocking_counter.h"
#include "absl/synchronization/notification.h"
#include "common/net/access.h"

namespace p2a::server::testing {

namespace v1 = point2act::v1;

std::string FleetRobot(int robot) { return absl::StrFormat("robot-%d", robot); }

std::string FleetToken(int robot) { return absl::StrFormat("fleet-token-%04d-0123456789", robot); }

std::shared_ptr<const net::TokenTable> FleetTokens(int robots) {
  std::string table;
  for (int i = 0; i < robots; ++i) {
    absl::StrAppendFormat(&table, "%s %s\n", FleetRobot(i), FleetToken(i));
  }
  return std::make_shared<const net::TokenTable>(net::TokenTable::Parse(table, "fleet").value());
}

std::vector<FleetRun> RunFleet(const std::string& target, int robots, bool tokens,
                               const v1::SessionConfig& config,
                               const std::vector<v1::Frame>& frames, const RunOptions& options) {
  std::vector<FleetRun> runs(robots);
  std::vector<std::thread> threads;
  absl::BlockingCounter connected(robots);
  absl::Notification go;
  for (int i = 0; i < robots; ++i) {
    threads.emplace_back([&, i] {
      grpc::ChannelArguments args;
      args.SetMaxReceiveMessageSize(64 << 20);
      // Its own channel (a connection of its own, as a robot has), ready before the start.
      net::ClientAccess access;
      if (tokens) access.token = FleetToken(i);
      std::shared_ptr<grpc::Channel> channel = net::MakeChannel(target, access, args).value();
      std::unique_ptr<v1::Grounding::Stub> stub = v1::Grounding::NewStub(channel);
      channel->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(5));
      connected.DecrementCount();
      go.WaitForNotification();
      const auto start = std::chrono::steady_clock::now();
      runs[i].run = RunGround(*stub, config, frames, options);
      runs[i].latency_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    });
  }
  connected.Wait();
  go.Notify();
  for (std::thread& t : threads) t.join();
  return runs;
}

}  // namespace p2a::server::testing
