// A small HTTP/1.1 server on 127.0.0.1 for tests: one thread per connection, one request per
// connection (Connection: close), a handler that maps the request to a status and a body. Enough
// to stand in for an MLLM host; not a general server.
#pragma once

#include <atomic>
#include <functional>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "absl/synchronization/mutex.h"

namespace p2a::testing {

struct HttpRequest {
  std::string method;
  std::string path;
  std::map<std::string, std::string> headers;  // names in lower case
  std::string body;
};

struct HttpResponse {
  int status = 200;
  std::string body;
  std::string content_type = "application/json";
  // false: no Content-Length, the body ends when the connection closes (as a streaming host's).
  bool content_length = true;
};

class LoopbackHttpServer {
 public:
  using Handler = std::function<HttpResponse(const HttpRequest&)>;

  // Listens on a port the OS picks; aborts the test binary when it cannot.
  explicit LoopbackHttpServer(Handler handler);
  // Stops listening and waits for the connections' threads (a slow handler delays this).
  ~LoopbackHttpServer();

  int port() const { return port_; }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }

 private:
  void Accept();
  void Serve(int fd);

  Handler handler_;
  int listen_fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stopping_ = false;
  std::thread acceptor_;
  absl::Mutex mu_;
  std::vector<std::thread> connections_ ABSL_GUARDED_BY(mu_);
};

}  // namespace p2a::testing
