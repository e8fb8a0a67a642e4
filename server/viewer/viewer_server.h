// p2a-server's browser viewer: an HTTP server (cpp-httplib, its own port) with one page that
// lists the sessions and shows one live, its scripts (three.js from npm, embedded at build time)
// and JSON endpoints. The endpoints print the protobuf messages of the gRPC API (protobuf JSON,
// the proto's field names) from the same session objects, and make the same calls as the gRPC
// service (ViewerCalls), so the page shows what a client of the API is told. Routes, the token
// and the JSON shapes: docs/ARCHITECTURE.md ("The browser viewer").
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "point2act/v1/grounding.pb.h"
#include "server/pipeline/session_pipeline.h"

namespace p2a::server {

// What the gRPC service does for a call, for the viewer's requests to go the same way.
class ViewerCalls {
 public:
  virtual ~ViewerCalls() = default;
  // The robot whose token `authorization` ("Bearer <token>"; null: none sent) carries, as for a
  // gRPC call's metadata: "" without access control, UNAUTHENTICATED otherwise.
  virtual absl::StatusOr<std::string> Authenticate(const std::string* authorization) const = 0;
  // ListSessions: the caller's sessions, newest first.
  virtual std::vector<std::shared_ptr<SessionPipeline>> ListSessions(const std::string& caller) = 0;
  // The lookup of GetResult and the other calls that name a session: INVALID_ARGUMENT for a
  // malformed id, NOT_FOUND (another robot's session too).
  virtual absl::StatusOr<std::shared_ptr<SessionPipeline>> Session(const std::string& caller,
                                                                   const std::string& id) = 0;
  // AddPrompt, with its checks; `done` is called once, on any thread.
  virtual void AddPrompt(const std::string& caller, const point2act::v1::AddPromptRequest& request,
                         absl::Time deadline, SessionPipeline::AddPromptDone done) = 0;
};

struct ViewerOptions {
  std::string listen;  // "host:port"; port 0 picks a free one
  // PEM certificate chain and key: serve HTTPS (the server's --tls-cert and --tls-key, so that a
  // token sent to the page is as protected as on the gRPC port). Empty: plain HTTP.
  std::string tls_cert_file;
  std::string tls_key_file;
  // How long a POST of a prompt waits for its answer (the MLLM calls' deadline, then the refit).
  absl::Duration add_prompt_timeout = absl::Seconds(60);
  // Host names the viewer answers to besides its own: "name" (any port) or "name:port", e.g. a
  // reverse proxy's. Its own are localhost, an IP address and this machine's name, each with the
  // viewer's port; a request with any other Host header is refused (DNS rebinding).
  std::vector<std::string> allowed_hosts;
};

// The header of a write (POST) without a token table: the per-process token that the viewer's
// page carries in <meta name="p2a-write-token">, which another site's page cannot read.
inline constexpr char kViewerWriteTokenHeader[] = "X-P2A-Write-Token";

// A file the viewer serves, embedded into the binary at build time (viewer_assets.cc).
struct ViewerAsset {
  const char* path;  // e.g. "/assets/three.module.js"
  const char* content_type;
  std::string_view bytes;
};
const std::vector<ViewerAsset>& ViewerAssets();

class ViewerServer {
 public:
  // Listens and serves on its own threads until destroyed. INVALID_ARGUMENT for a listen address
  // that is not host:port, an allowed host that is not a name or name:port, or a certificate or
  // key that does not load, UNAVAILABLE when it cannot listen. `calls` outlives the server.
  static absl::StatusOr<std::unique_ptr<ViewerServer>> Start(const ViewerOptions& options,
                                                             ViewerCalls* calls);
  ~ViewerServer();  // stops listening and waits for the requests being served

  int port() const;

 private:
  struct Impl;
  explicit ViewerServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace p2a::server
