// libFuzzer target: p2a-server's Ground stream (grounding.proto) as a robot drives it, a sequence
// of GroundRequests on one call, against a whole GroundingServer on loopback in this process. The
// server must end every call by itself, soon, with a status the API documents for bad input or
// its limits, send only events a client can read (valid UTF-8, a fatal error or the result last)
// and go on answering afterwards.
//
// Input: one flags byte, then up to kMaxMessages chunks, each a 2-byte little-endian length and
// that many bytes of a serialized GroundRequest (a chunk that does not parse is skipped). Flag
// bit 0 set: the client never closes its side (no WritesDone), so that a stream without an end
// of capture is ended by the server's stream_idle_timeout. The frames of a session in RGB mode
// are not sent (SplitRequests says why).
//
// The seeds in fuzz/corpus/ground_stream_fuzzer/ are written by fuzz/make_ground_seeds.py
// (Python's standard library and protoc --encode): whole sessions of 32x24 PNG frames with 16-bit
// depth, a frame before the config, two configs, an empty request, a config then nothing.
#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>
#include <google/protobuf/stubs/logging.h>
#include <grpcpp/grpcpp.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "common/util/utf8.h"
#include "fuzz/fuzz_check.h"
#include "point2act/v1/grounding.grpc.pb.h"
#include "server/pipeline/pointing_client.h"
#include "server/service/grounding_server.h"

namespace {

namespace v1 = point2act::v1;
using google::protobuf::FieldDescriptor;

constexpr int kMaxMessages = 16;
// Below libFuzzer's -timeout (10 s in run_fuzzer), so that a call the server never ends is
// reported as this target's invariant, with the events read so far, not as a bare timeout.
constexpr auto kCallDeadline = std::chrono::seconds(8);
constexpr auto kListDeadline = std::chrono::seconds(5);
// How long a session may go on running on the scheduler after its call has ended.
constexpr absl::Duration kQuietWithin = absl::Seconds(5);

// The MLLM, answered at once: one point in the middle of every view. The pipeline's path past
// the answer (masks, fusion, modes) is what the stream reaches; the proxy has fuzzers of its own.
class InstantPointing final : public p2a::server::PointingClient {
 public:
  void Ask(p2a::server::PointingQuestion question, p2a::server::PointingCallback done) override {
    p2a::server::PointingAnswer answer;
    answer.points = {{0.5, 0.5}};
    answer.raw_text = "<point x=\"50\" y=\"50\">";
    done(std::move(answer));
  }
};

struct Loopback {
  std::unique_ptr<p2a::server::GroundingServer> server;
  std::unique_ptr<v1::Grounding::Stub> stub;
};

// One server for the whole run, with limits that keep an input fast: small images and few
// frames, a small field, short timeouts and a short keep of finished sessions. Never freed: it
// stays reachable from this static, which LeakSanitizer accepts, and a server torn down in exit's
// static destructors would race gRPC's own.
Loopback& TheServer() {
  static Loopback* loopback = [] {
    // Every rejected call logs a warning: thousands a minute would drown libFuzzer's output.
    spdlog::set_level(spdlog::level::off);
    // So does protobuf for every chunk of invalid UTF-8 it refuses to parse (SplitRequests).
    google::protobuf::SetLogHandler(nullptr);
    p2a::server::GroundingServerOptions options;
    options.listen = "127.0.0.1:0";
    options.limits.max_frames = 8;
    options.limits.max_image_width = 64;
    options.limits.max_image_height = 64;
    options.limits.max_voxels = 100'000;
    options.limits.rgb_rays_per_batch = 64;
    options.limits.pointing_timeout = absl::Seconds(2);
    options.store.max_sessions = 8;
    options.store.session_ttl = absl::Seconds(2);
    options.scheduling.cpu_workers = 2;
    // An input that never closes its side costs this much; the seeds' calls take ~20 ms.
    options.stream_idle_timeout = absl::Milliseconds(500);
    options.drain_timeout = absl::Seconds(1);
    auto* out = new Loopback;
    absl::StatusOr<std::unique_ptr<p2a::server::GroundingServer>> server =
        p2a::server::GroundingServer::Start(options, std::make_unique<InstantPointing>(),
                                            /*grasps=*/nullptr);
    P2A_FUZZ_CHECK(server.ok(), server.status().ToString());
    out->server = *std::move(server);
    out->stub = v1::Grounding::NewStub(grpc::CreateChannel(
        absl::StrCat("127.0.0.1:", out->server->port()), grpc::InsecureChannelCredentials()));
    return out;
  }();
  return *loopback;
}

// The input's requests, in order; chunks that are not a GroundRequest are left out, and so are
// the frames of a session in RGB mode: its NeRF trains on every frame, which in this sanitized
// build took over two minutes for two 32x24 frames and 20 iterations. Its config is still sent
// and checked, and its call ends without frames.
std::vector<v1::GroundRequest> SplitRequests(const uint8_t* data, size_t size) {
  std::vector<v1::GroundRequest> requests;
  bool configured = false, rgb = false;
  size_t at = 0;
  for (int i = 0; i < kMaxMessages && at + 2 <= size; ++i) {
    const size_t length = std::min<size_t>(data[at] | (data[at + 1] << 8), size - at - 2);
    at += 2;
    v1::GroundRequest request;
    const bool parsed = request.ParseFromArray(data + at, static_cast<int>(length));
    at += length;
    if (!parsed) continue;
    if (request.has_config() && !configured) {
      configured = true;
      rgb = request.config().mode() == v1::GROUNDING_MODE_RGB;
    }
    if (rgb && request.has_frame()) continue;
    requests.push_back(std::move(request));
  }
  return requests;
}

// Once a call has ended, its session lets go of its running place and its tasks finish: a
// session left running would hold the place from others (and race the process's exit).
void CheckQuiet(p2a::server::GroundingServer& server, const std::string& after) {
  const absl::Time until = absl::Now() + kQuietWithin;
  while (true) {
    int sessions = 0, tasks = 0;
    for (const p2a::server::Scheduler::DeviceLoad& device : server.scheduler().Load()) {
      sessions += device.sessions;
      tasks += device.queued_tasks + device.running_tasks;
    }
    if (sessions == 0 && tasks == 0) return;
    P2A_FUZZ_CHECK(absl::Now() < until,
                   absl::StrCat(sessions, " sessions and ", tasks, " tasks still running ",
                                absl::FormatDuration(kQuietWithin), " after: ", after));
    absl::SleepFor(absl::Milliseconds(2));
  }
}

// Every string of the message and its submessages is valid UTF-8: a client in another language
// (Python's protobuf) refuses the whole event otherwise.
void CheckStrings(const google::protobuf::Message& message, const std::string& path) {
  const google::protobuf::Reflection* reflection = message.GetReflection();
  std::vector<const FieldDescriptor*> fields;
  reflection->ListFields(message, &fields);
  for (const FieldDescriptor* field : fields) {
    const std::string name = absl::StrCat(path, ".", field->name());
    const int n = field->is_repeated() ? reflection->FieldSize(message, field) : 1;
    for (int i = 0; i < n; ++i) {
      if (field->type() == FieldDescriptor::TYPE_STRING) {
        const std::string text = field->is_repeated()
                                     ? reflection->GetRepeatedString(message, field, i)
                                     : reflection->GetString(message, field);
        P2A_FUZZ_CHECK(!p2a::FirstInvalidUtf8(text).has_value(),
                       absl::StrCat(name, ": ", p2a::LogSafe(text)));
      } else if (field->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
        CheckStrings(field->is_repeated() ? reflection->GetRepeatedMessage(message, field, i)
                                          : reflection->GetMessage(message, field),
                     name);
      }
    }
  }
}

// The codes grounding.proto names for a call that ends: OK after the result, bad input, a full
// server, a session that cannot be grounded, an MLLM or device that failed, the server's idle
// timeout, and a session id already in use (session_store.h).
bool DocumentedEnd(const grpc::Status& status) {
  switch (status.error_code()) {
    case grpc::StatusCode::OK:
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
    case grpc::StatusCode::FAILED_PRECONDITION:
    case grpc::StatusCode::UNAVAILABLE:
      return true;
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return absl::StrContains(status.error_message(), "stream_idle_timeout");
    case grpc::StatusCode::ALREADY_EXISTS:
      return absl::StartsWith(status.error_message(), "config.session_id:");
    default:
      return false;
  }
}

std::string Describe(const grpc::Status& status, const std::vector<v1::GroundEvent>& events) {
  std::string out =
      absl::StrCat("status ", status.error_code(), " \"", p2a::LogSafe(status.error_message()),
                   "\" after ", events.size(), " events");
  for (const v1::GroundEvent& event : events) {
    absl::StrAppend(&out, "; ", p2a::LogSafe(event.ShortDebugString(), 300));
  }
  return out;
}

void RunCall(const std::vector<v1::GroundRequest>& requests, bool close_writes) {
  Loopback& loopback = TheServer();
  grpc::ClientContext context;
  const auto deadline = std::chrono::system_clock::now() + kCallDeadline;
  context.set_deadline(deadline);
  std::unique_ptr<grpc::ClientReaderWriter<v1::GroundRequest, v1::GroundEvent>> stream =
      loopback.stub->Ground(&context);
  std::set<int> sent_frames;
  for (const v1::GroundRequest& request : requests) {
    if (request.has_frame()) sent_frames.insert(request.frame().index());
    // A write fails once the server has ended the call; the rest are not sent.
    if (!stream->Write(request)) break;
  }
  if (close_writes) stream->WritesDone();

  std::vector<v1::GroundEvent> events;
  v1::GroundEvent event;
  std::set<int> accepted;
  while (stream->Read(&event)) {
    P2A_FUZZ_CHECK(
        events.empty() || !(events.back().has_result() ||
                            (events.back().has_error() && events.back().error().fatal())),
        "an event after the last: " + Describe(grpc::Status::OK, events));
    CheckStrings(event, "event");
    if (event.has_frame_accepted()) {
      const int index = event.frame_accepted().frame_index();
      P2A_FUZZ_CHECK(sent_frames.count(index) == 1,
                     absl::StrCat("accepted frame ", index, " was never sent"));
      P2A_FUZZ_CHECK(accepted.insert(index).second,
                     absl::StrCat("frame ", index, " accepted twice"));
    }
    events.push_back(event);
  }
  const grpc::Status status = stream->Finish();
  P2A_FUZZ_CHECK(std::chrono::system_clock::now() < deadline ||
                     status.error_code() != grpc::StatusCode::DEADLINE_EXCEEDED ||
                     absl::StrContains(status.error_message(), "stream_idle_timeout"),
                 "the server never ended the call: " + Describe(status, events));
  P2A_FUZZ_CHECK(DocumentedEnd(status), "undocumented end: " + Describe(status, events));
  P2A_FUZZ_CHECK(!p2a::FirstInvalidUtf8(status.error_message()).has_value(),
                 Describe(status, events));
  // The call's status is its last event's: the result's OK or the fatal error's code.
  if (status.ok()) {
    P2A_FUZZ_CHECK(!events.empty() && events.back().has_result(),
                   "OK without a result: " + Describe(status, events));
  } else if (!events.empty() && events.back().has_error() && events.back().error().fatal()) {
    P2A_FUZZ_CHECK(events.back().error().code() == status.error_code(),
                   "fatal error's code is not the call's: " + Describe(status, events));
  }

  // For replaying one input: what the call did.
  if (std::getenv("GROUND_STREAM_FUZZER_VERBOSE") != nullptr) {
    std::fprintf(stderr, "%s\n", Describe(status, events).c_str());
  }
  CheckQuiet(*loopback.server, Describe(status, events));
  // The server still serves.
  grpc::ClientContext list_context;
  list_context.set_deadline(std::chrono::system_clock::now() + kListDeadline);
  v1::ListSessionsResponse sessions;
  const grpc::Status listed =
      loopback.stub->ListSessions(&list_context, v1::ListSessionsRequest(), &sessions);
  P2A_FUZZ_CHECK(listed.ok(), "ListSessions after the call: " + listed.error_message());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const bool close_writes = (data[0] & 1) == 0;
  RunCall(SplitRequests(data + 1, size - 1), close_writes);
  return 0;
}
