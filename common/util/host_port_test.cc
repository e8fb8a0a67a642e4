#include "common/util/host_port.h"

#include <gtest/gtest.h>

namespace p2a {
namespace {

TEST(HostPortTest, SplitsAtTheLastColon) {
  absl::StatusOr<HostPort> a = ParseHostPort("listen", "0.0.0.0:50051");
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->host, "0.0.0.0");
  EXPECT_EQ(a->port, 50051);
  absl::StatusOr<HostPort> v6 = ParseHostPort("listen", "[::1]:0");
  ASSERT_TRUE(v6.ok()) << v6.status();
  EXPECT_EQ(v6->host, "[::1]");
  EXPECT_EQ(v6->port, 0);
  EXPECT_EQ(v6->BareHost(), "::1");
  EXPECT_EQ(a->BareHost(), "0.0.0.0");
  absl::StatusOr<HostPort> any_host = ParseHostPort("listen", ":8080");
  ASSERT_TRUE(any_host.ok()) << any_host.status();
  EXPECT_EQ(any_host->host, "");
  EXPECT_EQ(any_host->port, 8080);
}

TEST(HostPortTest, BadTextNamesTheFieldAndTheText) {
  for (const char* bad : {"localhost", "localhost:", "host:65536", "host:-1", "host:http", ""}) {
    absl::StatusOr<HostPort> parsed = ParseHostPort("metrics_listen", bad);
    ASSERT_FALSE(parsed.ok()) << bad;
    EXPECT_EQ(parsed.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(parsed.status().message(),
              std::string("metrics_listen: \"") + bad + "\" is not host:port");
  }
}

}  // namespace
}  // namespace p2a
