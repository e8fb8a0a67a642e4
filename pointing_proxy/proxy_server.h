// The pointing proxy's gRPC server: point2act.v1.Pointing (pointing.proto) over a PointingCore,
// with the standard health service (grpc.health.v1) and server reflection. Requests are checked
// at this edge (errors name the field) and answered on a pool of worker threads; gRPC headers
// stay in the .cc.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "common/io/image_codec.h"
#include "common/net/access_options.h"
#include "pointing_proxy/pointing_core.h"

namespace p2a::proxy {

struct ServerOptions {
  std::string listen = "0.0.0.0:50061";  // "127.0.0.1:0" picks a free port
  int workers = 32;                      // requests served at once
  int max_queue = 256;                   // requests waiting for a worker
  int max_prompt_chars = 1000;
  int64_t max_image_bytes = 20 << 20;
  // The most one image may take decoded (width x height x channels x bytes per sample, read
  // from its header before decoding).
  int64_t max_decoded_image_bytes = kMaxDecodedBytes;
  // With a token table every call must carry a client's token; null: none asked for.
  std::shared_ptr<const net::TokenTable> tokens;
  net::ServerTls tls;
};

class ProxyServer {
 public:
  // Listens and serves until Shutdown() or destruction. UNAVAILABLE, naming the address, when it
  // cannot listen, a port that another process serves on included (no SO_REUSEPORT).
  static absl::StatusOr<std::unique_ptr<ProxyServer>> Start(const ServerOptions& options,
                                                            std::unique_ptr<PointingCore> core);
  ~ProxyServer();

  int port() const;  // the port listened on (the one picked, for port 0)
  PointingCore& core();
  void Wait();      // blocks until Shutdown() (from another thread or a signal handler's thread)
  void Shutdown();  // stops taking calls; waits up to a second for running ones

 private:
  struct Impl;
  explicit ProxyServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace p2a::proxy
