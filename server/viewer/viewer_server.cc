#include "server/viewer/viewer_server.h"

#include <arpa/inet.h>
#include <google/protobuf/util/json_util.h>
#include <unistd.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <thread>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_replace.h"
#include "absl/synchronization/notification.h"
#include "common/util/host_port.h"
#include "common/util/logging.h"
#include "common/util/utf8.h"
// Last: it pulls <resolv.h>, whose _res macro breaks Eigen headers included after it.
#include <httplib.h>

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

// A session id in a route: SessionConfig.session_id's characters.
constexpr char kSessionRoute[] = "/api/sessions/([A-Za-z0-9_-]{1,64})";

// Protobuf JSON as `p2a ground` writes result.json: the proto's field names (X_WC, p_W) and
// zero values printed.
std::string ToJson(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  std::string json;
  // Printing a message that was built in this process cannot fail.
  (void)google::protobuf::util::MessageToJsonString(message, &json, options);
  return json;
}

int HttpStatus(absl::StatusCode code) {
  switch (code) {
    case absl::StatusCode::kOk:
      return 200;
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kOutOfRange:
      return 400;
    case absl::StatusCode::kUnauthenticated:
      return 401;
    case absl::StatusCode::kPermissionDenied:
      return 403;
    case absl::StatusCode::kNotFound:
      return 404;
    case absl::StatusCode::kAlreadyExists:
    case absl::StatusCode::kAborted:
    case absl::StatusCode::kCancelled:
    case absl::StatusCode::kFailedPrecondition:
      return 409;
    case absl::StatusCode::kResourceExhausted:
      return 429;
    case absl::StatusCode::kUnavailable:
      return 503;
    case absl::StatusCode::kDeadlineExceeded:
      return 504;
    default:
      return 500;
  }
}

// {"code": <gRPC code number>, "status": "NOT_FOUND", "message": "..."}
nlohmann::json StatusJson(const absl::Status& status) {
  return {{"code", static_cast<int>(status.code())},
          {"status", absl::StatusCodeToString(status.code())},
          {"message", std::string(status.message())}};
}

void ReplyError(const absl::Status& status, httplib::Response& response) {
  response.status = HttpStatus(status.code());
  if (status.code() == absl::StatusCode::kUnauthenticated) {
    response.set_header("WWW-Authenticate", "Bearer");
  }
  response.set_content(StatusJson(status).dump(), "application/json");
}

std::string HtmlEscape(absl::string_view text) {
  return absl::StrReplaceAll(
      text, {{"&", "&amp;"}, {"<", "&lt;"}, {">", "&gt;"}, {"\"", "&quot;"}, {"'", "&#39;"}});
}

// The page a browser gets without a (good) token: why, and a form that opens the viewer with one.
std::string TokenPage(const absl::Status& why) {
  return absl::StrCat(
      "<!doctype html><html><head><meta charset=\"utf-8\"><title>Point2Act viewer</title></head>"
      "<body style=\"font-family: sans-serif\"><h1>Point2Act viewer</h1><p>",
      HtmlEscape(why.message()),
      "</p><form method=\"get\" action=\"/\"><label>Robot token <input name=\"token\" "
      "type=\"password\" autofocus></label> <button type=\"submit\">Open</button></form>"
      "</body></html>");
}

const ViewerAsset* FindAsset(std::string_view path) {
  for (const ViewerAsset& asset : ViewerAssets()) {
    if (path == asset.path) return &asset;
  }
  return nullptr;
}

// A Host header's host, lowercased ("[::1]" bracketed), and its port (0: none given).
struct HostName {
  std::string host;
  int port = 0;
};

std::optional<HostName> ParseHostName(absl::string_view text) {
  HostName out;
  absl::string_view rest;
  if (absl::StartsWith(text, "[")) {
    const size_t close = text.find(']');
    if (close == absl::string_view::npos) return std::nullopt;
    out.host = std::string(text.substr(0, close + 1));
    rest = text.substr(close + 1);
  } else {
    const size_t colon = text.find(':');
    out.host = std::string(text.substr(0, colon));
    rest = colon == absl::string_view::npos ? "" : text.substr(colon);
  }
  if (out.host.empty() || out.host == "[]") return std::nullopt;
  for (char c : out.host) {
    const bool ok = absl::ascii_isalnum(c) || c == '.' || c == '-' || c == '_' || c == ':' ||
                    c == '[' || c == ']';
    if (!ok) return std::nullopt;
  }
  if (!rest.empty()) {
    const absl::string_view digits = rest.substr(1);
    if (rest[0] != ':' || digits.empty() || digits.size() > 5 ||
        !std::all_of(digits.begin(), digits.end(), absl::ascii_isdigit) ||
        !absl::SimpleAtoi(digits, &out.port) || out.port == 0 || out.port > 65535) {
      return std::nullopt;
    }
  }
  absl::AsciiStrToLower(&out.host);
  return out;
}

// An IP address cannot be rebound to another machine, unlike a DNS name.
bool IsIpAddress(const std::string& host) {
  in6_addr v6;
  in_addr v4;
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') {
    return inet_pton(AF_INET6, host.substr(1, host.size() - 2).c_str(), &v6) == 1;
  }
  return inet_pton(AF_INET, host.c_str(), &v4) == 1;
}

// The name the server prints the viewer's address with when it listens on a wildcard host.
std::string MachineName() {
  char name[256] = {};
  if (gethostname(name, sizeof(name) - 1) != 0) return "";
  return absl::AsciiStrToLower(name);
}

std::string RandomToken() {
  std::random_device random;
  std::string out;
  for (int i = 0; i < 8; ++i) absl::StrAppendFormat(&out, "%08x", random());
  return out;
}

// Compares in time that does not depend on where the texts differ.
bool SameSecret(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

bool IsRead(const std::string& method) {
  return method == "GET" || method == "HEAD" || method == "OPTIONS";
}

constexpr char kWriteTokenMeta[] = "<meta name=\"p2a-write-token\" content=\"\">";

// The value an async call hands over, waited for by the HTTP thread.
template <typename T>
struct Pending {
  absl::Notification done;
  absl::StatusOr<T> value = absl::UnknownError("not answered");
};

}  // namespace

struct ViewerServer::Impl {
  ~Impl() {
    if (thread.joinable()) {
      http->stop();
      thread.join();
    }
  }

  // Only the viewer's own addresses and the allowed names: another name's page could read the
  // viewer after its DNS name was rebound to this machine.
  absl::Status CheckHost(const httplib::Request& request) const {
    const std::string value = request.get_header_value("Host");
    const std::optional<HostName> name = ParseHostName(value);
    if (name && AllowedHost(*name)) return absl::OkStatus();
    return absl::PermissionDeniedError(absl::StrFormat(
        "Host: '%s' is not this viewer's address (localhost, an IP address or %s, with port %d) "
        "nor one of --viewer-allowed-hosts",
        LogSafe(value), machine_name.empty() ? "this machine's name" : machine_name, port));
  }

  bool AllowedHost(const HostName& name) const {
    for (const HostName& allowed : allowed_hosts) {
      if (allowed.host == name.host && (allowed.port == 0 || allowed.port == name.port)) {
        return true;
      }
    }
    const int sent_port = name.port != 0 ? name.port : (https ? 443 : 80);
    if (sent_port != port) return false;
    return name.host == "localhost" || IsIpAddress(name.host) ||
           (!machine_name.empty() && name.host == machine_name);
  }

  // A write comes from the viewer's own page: its Origin (or, without one, a content type that a
  // plain form cannot send) and a token another site's page cannot know.
  absl::Status CheckWrite(const httplib::Request& request) const {
    if (request.has_header("Origin")) {
      const std::string origin = request.get_header_value("Origin");
      const std::string own =
          absl::StrCat(https ? "https://" : "http://", request.get_header_value("Host"));
      if (!absl::EqualsIgnoreCase(origin, own)) {
        return absl::PermissionDeniedError(
            absl::StrFormat("Origin: '%s' is not this viewer's ('%s'); a write from another "
                            "site's page is refused",
                            LogSafe(origin), LogSafe(own)));
      }
    } else if (const std::string type = request.get_header_value("Content-Type");
               !absl::StartsWithIgnoreCase(type, "application/json")) {
      return absl::PermissionDeniedError(absl::StrFormat(
          "Content-Type: '%s' in a write without an Origin header; send application/json",
          LogSafe(type)));
    }
    if (tokens_required) return absl::OkStatus();  // the route asks for a robot's token
    const std::string sent = request.get_header_value(kViewerWriteTokenHeader);
    if (SameSecret(sent, write_token)) return absl::OkStatus();
    return absl::PermissionDeniedError(
        absl::StrFormat("%s: '%s' is not this viewer's write token (its page carries it)",
                        kViewerWriteTokenHeader, LogSafe(sent, 80)));
  }

  // Every request passes here before its route; a refusal is a 403 that says why.
  httplib::Server::HandlerResponse Guard(const httplib::Request& request,
                                         httplib::Response& response) const {
    absl::Status status = CheckHost(request);
    if (status.ok() && !IsRead(request.method)) status = CheckWrite(request);
    if (status.ok()) return httplib::Server::HandlerResponse::Unhandled;
    ReplyError(status, response);
    return httplib::Server::HandlerResponse::Handled;
  }

  // The caller, from the Authorization header (as a gRPC call's metadata) or else the `token`
  // query parameter (for the page's link and its images).
  absl::StatusOr<std::string> Caller(const httplib::Request& request) const {
    if (request.has_header("Authorization")) {
      const std::string value = request.get_header_value("Authorization");
      return calls->Authenticate(&value);
    }
    if (request.has_param("token")) {
      const std::string value = absl::StrCat("Bearer ", request.get_param_value("token"));
      return calls->Authenticate(&value);
    }
    return calls->Authenticate(nullptr);
  }

  // The session the route names, for the caller; the error has been replied otherwise.
  std::shared_ptr<SessionPipeline> SessionOf(const httplib::Request& request,
                                             httplib::Response& response) {
    absl::StatusOr<std::string> caller = Caller(request);
    if (!caller.ok()) {
      ReplyError(caller.status(), response);
      return nullptr;
    }
    absl::StatusOr<std::shared_ptr<SessionPipeline>> session =
        calls->Session(*caller, request.matches[1]);
    if (!session.ok()) {
      ReplyError(session.status(), response);
      return nullptr;
    }
    return *std::move(session);
  }

  void Page(const httplib::Request& request, httplib::Response& response) {
    if (absl::StatusOr<std::string> caller = Caller(request); !caller.ok()) {
      response.status = 401;
      response.set_content(TokenPage(caller.status()), "text/html; charset=utf-8");
      return;
    }
    const ViewerAsset* page = FindAsset("/index.html");
    const std::string meta = absl::StrFormat("<meta name=\"p2a-write-token\" content=\"%s\">",
                                             tokens_required ? "" : write_token);
    response.set_header("Cache-Control", "no-store");  // the token is this process's
    const absl::string_view html(page->bytes.data(), page->bytes.size());
    response.set_content(absl::StrReplaceAll(html, {{kWriteTokenMeta, meta}}), page->content_type);
  }

  void Asset(const httplib::Request& request, httplib::Response& response) {
    const ViewerAsset* asset = FindAsset(request.path);
    if (asset == nullptr) {
      return ReplyError(absl::NotFoundError(absl::StrFormat("path: no file '%s'", request.path)),
                        response);
    }
    response.set_content(asset->bytes.data(), asset->bytes.size(), asset->content_type);
  }

  // ListSessionsResponse.
  void List(const httplib::Request& request, httplib::Response& response) {
    absl::StatusOr<std::string> caller = Caller(request);
    if (!caller.ok()) return ReplyError(caller.status(), response);
    v1::ListSessionsResponse list;
    for (const std::shared_ptr<SessionPipeline>& s : calls->ListSessions(*caller)) {
      *list.add_sessions() = s->Summary();
    }
    response.set_content(ToJson(list), "application/json");
  }

  // {"summary": SessionSummary, "frames": [Frame], "events": [{"seq": N, "event": GroundEvent}],
  //  "last_seq": N, "journal": {"errors", "dropped", "entries", "bytes"} (JournalCounts),
  //  "result": GroundingResult} with "result_status" (the error GetResult gives) in place of
  //  "result" while there is none. `after` leaves out the events up to that seq.
  void Snapshot(const httplib::Request& request, httplib::Response& response) {
    int64_t after = 0;
    if (request.has_param("after")) {
      const std::string text = request.get_param_value("after");
      if (!absl::SimpleAtoi(text, &after) || after < 0) {
        return ReplyError(absl::InvalidArgumentError(absl::StrFormat(
                              "after: '%s' is not an event sequence number (0, 1, ...)", text)),
                          response);
      }
    }
    std::shared_ptr<SessionPipeline> session = SessionOf(request, response);
    if (session == nullptr) return;
    std::string out = absl::StrCat("{\"summary\":", ToJson(session->Summary()), ",\"frames\":[");
    const std::vector<ViewerFrame> frames = session->ViewerFrames();
    for (size_t i = 0; i < frames.size(); ++i) {
      absl::StrAppend(&out, i == 0 ? "" : ",", ToJson(frames[i].frame));
    }
    out += "],\"events\":[";
    const std::vector<JournalEntry> events = session->EventsAfter(after);
    for (size_t i = 0; i < events.size(); ++i) {
      absl::StrAppend(&out, i == 0 ? "" : ",", "{\"seq\":", events[i].seq,
                      ",\"event\":", ToJson(events[i].event), "}");
    }
    absl::StrAppend(&out, "],\"last_seq\":", events.empty() ? after : events.back().seq);
    const JournalCounts journal = session->Journal();
    absl::StrAppend(&out, ",\"journal\":{\"errors\":", journal.errors,
                    ",\"dropped\":", journal.dropped, ",\"entries\":", journal.entries,
                    ",\"bytes\":", journal.bytes, "}");
    absl::StatusOr<v1::GroundingResult> result = session->Result();
    if (result.ok()) {
      absl::StrAppend(&out, ",\"result\":", ToJson(*result), "}");
    } else {
      absl::StrAppend(&out, ",\"result_status\":", StatusJson(result.status()).dump(), "}");
    }
    response.set_content(out, "application/json");
  }

  // GroundingResult, as GetResult.
  void Result(const httplib::Request& request, httplib::Response& response) {
    std::shared_ptr<SessionPipeline> session = SessionOf(request, response);
    if (session == nullptr) return;
    absl::StatusOr<v1::GroundingResult> result = session->Result();
    if (!result.ok()) return ReplyError(result.status(), response);
    response.set_content(ToJson(*result), "application/json");
  }

  void Thumbnail(const httplib::Request& request, httplib::Response& response) {
    std::shared_ptr<SessionPipeline> session = SessionOf(request, response);
    if (session == nullptr) return;
    int index = -1;
    (void)absl::SimpleAtoi(request.matches[2].str(), &index);  // the route's digits
    for (const ViewerFrame& f : session->ViewerFrames()) {
      if (f.frame.index() != index) continue;
      response.set_header("Cache-Control", "max-age=3600");
      response.set_content(f.thumbnail_jpeg, "image/jpeg");
      return;
    }
    ReplyError(absl::NotFoundError(absl::StrFormat("frame: session %s has no accepted frame %d",
                                                   session->id(), index)),
               response);
  }

  // The cloud as ExportSession's point_cloud.ply.
  void Cloud(const httplib::Request& request, httplib::Response& response) {
    std::shared_ptr<SessionPipeline> session = SessionOf(request, response);
    if (session == nullptr) return;
    auto pending = std::make_shared<Pending<std::string>>();
    session->CloudPly([pending](absl::StatusOr<std::string> ply) {
      pending->value = std::move(ply);
      pending->done.Notify();
    });
    if (!pending->done.WaitForNotificationWithTimeout(absl::Seconds(60))) {
      return ReplyError(absl::DeadlineExceededError("cloud: not encoded within 60 s"), response);
    }
    if (!pending->value.ok()) return ReplyError(pending->value.status(), response);
    response.set_content(*pending->value, "application/octet-stream");
  }

  // POST of an AddPromptRequest (JSON; its session_id may be left out): the AddPromptResponse.
  void AddPrompt(const httplib::Request& request, httplib::Response& response) {
    absl::StatusOr<std::string> caller = Caller(request);
    if (!caller.ok()) return ReplyError(caller.status(), response);
    v1::AddPromptRequest add;
    if (const auto parsed = google::protobuf::util::JsonStringToMessage(request.body, &add);
        !parsed.ok()) {
      return ReplyError(absl::InvalidArgumentError(absl::StrFormat(
                            "body: not an AddPromptRequest in JSON: %s", parsed.ToString())),
                        response);
    }
    const std::string id = request.matches[1];
    if (!add.session_id().empty() && add.session_id() != id) {
      return ReplyError(absl::InvalidArgumentError(absl::StrFormat(
                            "session_id: '%s' in the body, but the path names session '%s'",
                            add.session_id(), id)),
                        response);
    }
    add.set_session_id(id);
    auto pending = std::make_shared<Pending<v1::AddPromptResponse>>();
    calls->AddPrompt(*caller, add, absl::Now() + options.add_prompt_timeout,
                     [pending](absl::StatusOr<v1::AddPromptResponse> added) {
                       pending->value = std::move(added);
                       pending->done.Notify();
                     });
    // The session's deadline ends the MLLM calls; the refit after them is short.
    if (!pending->done.WaitForNotificationWithTimeout(options.add_prompt_timeout +
                                                      absl::Seconds(30))) {
      return ReplyError(absl::DeadlineExceededError("prompt: no answer in time"), response);
    }
    if (!pending->value.ok()) return ReplyError(pending->value.status(), response);
    response.set_content(ToJson(*pending->value), "application/json");
  }

  absl::Status ReadAllowedHosts() {
    for (size_t i = 0; i < options.allowed_hosts.size(); ++i) {
      const std::string& entry = options.allowed_hosts[i];
      std::optional<HostName> name = ParseHostName(entry);
      if (!name) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "viewer_allowed_hosts[%d]: '%s' is not a host name or name:port", i, LogSafe(entry)));
      }
      allowed_hosts.push_back(*std::move(name));
    }
    return absl::OkStatus();
  }

  absl::Status Listen() {
    const std::string& listen = options.listen;
    absl::StatusOr<HostPort> address = ParseHostPort("viewer_listen", listen);
    if (!address.ok()) return address.status();
    if (absl::Status st = ReadAllowedHosts(); !st.ok()) return st;
    https = !options.tls_cert_file.empty();
    machine_name = MachineName();
    write_token = RandomToken();
    tokens_required = !calls->Authenticate(nullptr).ok();
    if (options.tls_cert_file.empty() != options.tls_key_file.empty()) {
      return absl::InvalidArgumentError(
          absl::StrFormat("tls_cert_file and tls_key_file: both or neither, got '%s' and '%s'",
                          options.tls_cert_file, options.tls_key_file));
    }
    if (options.tls_cert_file.empty()) {
      http = std::make_unique<httplib::Server>();
    } else {
      auto https = std::make_unique<httplib::SSLServer>(options.tls_cert_file.c_str(),
                                                        options.tls_key_file.c_str());
      if (!https->is_valid()) {
        return absl::InvalidArgumentError(
            absl::StrFormat("viewer: cannot serve HTTPS with the certificate '%s' and the key '%s'",
                            options.tls_cert_file, options.tls_key_file));
      }
      http = std::move(https);
    }
    const std::string host = address->BareHost();
    const int wanted = address->port;
    auto bind = [this](auto method) {
      return [this, method](const httplib::Request& q, httplib::Response& r) {
        (this->*method)(q, r);
      };
    };
    http->set_pre_routing_handler(
        [this](const httplib::Request& q, httplib::Response& r) { return Guard(q, r); });
    http->Get("/", bind(&Impl::Page));
    http->Get("/index.html", bind(&Impl::Page));
    http->Get("/assets/.*", bind(&Impl::Asset));
    http->Get("/api/sessions", bind(&Impl::List));
    http->Get(kSessionRoute, bind(&Impl::Snapshot));
    http->Get(absl::StrCat(kSessionRoute, "/result"), bind(&Impl::Result));
    http->Get(absl::StrCat(kSessionRoute, "/frames/([0-9]{1,9})\\.jpg"), bind(&Impl::Thumbnail));
    http->Get(absl::StrCat(kSessionRoute, "/cloud\\.ply"), bind(&Impl::Cloud));
    http->Post(absl::StrCat(kSessionRoute, "/prompts"), bind(&Impl::AddPrompt));
    http->set_payload_max_length(1 << 16);  // an AddPromptRequest: a prompt of 1000 characters
    // A connection holds a thread while it is kept alive: a browser keeps six open, and
    // requests that wait for an AddPrompt hold theirs, so threads to spare and short keep-alives.
    http->new_task_queue = [] { return new httplib::ThreadPool(32); };
    http->set_keep_alive_timeout(1);
    // httplib's default adds SO_REUSEPORT, with which a second server's viewer shares the port.
    http->set_socket_options([](socket_t sock) {
      const int yes = 1;
      setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
    });
    port = wanted == 0 ? http->bind_to_any_port(host)
                       : (http->bind_to_port(host, wanted) ? wanted : -1);
    if (port <= 0) {
      port = 0;
      return absl::UnavailableError(
          absl::StrFormat("viewer_listen: cannot serve on \"%s\"", listen));
    }
    thread = std::thread([this] { http->listen_after_bind(); });
    return absl::OkStatus();
  }

  ViewerOptions options;
  ViewerCalls* calls = nullptr;
  std::unique_ptr<httplib::Server> http;  // an SSLServer with TLS
  std::thread thread;
  int port = 0;
  bool https = false;
  std::vector<HostName> allowed_hosts;
  std::string machine_name;
  std::string write_token;       // without a token table: what a write must carry
  bool tokens_required = false;  // the server has a token table
};

absl::StatusOr<std::unique_ptr<ViewerServer>> ViewerServer::Start(const ViewerOptions& options,
                                                                  ViewerCalls* calls) {
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->calls = calls;
  if (absl::Status st = impl->Listen(); !st.ok()) return st;
  return std::unique_ptr<ViewerServer>(new ViewerServer(std::move(impl)));
}

ViewerServer::ViewerServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ViewerServer::~ViewerServer() = default;

int ViewerServer::port() const { return impl_->port; }

}  // namespace p2a::server
