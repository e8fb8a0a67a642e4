#include "server/viewer/viewer_server.h"

#include <google/protobuf/util/json_util.h>

#include <nlohmann/json.hpp>
#include <thread>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_replace.h"
#include "absl/synchronization/notification.h"
#include "common/util/host_port.h"
#include "common/util/logging.h"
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
    response.set_content(page->bytes.data(), page->bytes.size(), page->content_type);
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
  //  "last_seq": N, "result": GroundingResult} with "result_status" (the error GetResult gives)
  // in place of "result" while there is none. `after` leaves out the events up to that seq.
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

  absl::Status Listen() {
    const std::string& listen = options.listen;
    absl::StatusOr<HostPort> address = ParseHostPort("viewer_listen", listen);
    if (!address.ok()) return address.status();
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
