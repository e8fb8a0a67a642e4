// Attacks on the pointing proxy (p2a-proxy), each replayed against the proxy in-process on
// loopback, behind a fake MLLM host where the attack comes from the host: a host body that is not
// UTF-8, a host reply without end, a PNG bomb, and a second proxy on a port already served.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <zlib.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/time/clock.h"
#include "common/io/image_codec.h"
#include "common/util/utf8.h"
#include "point2act/v1/pointing.grpc.pb.h"
#include "pointing_proxy/openai_backend.h"
#include "pointing_proxy/pointing_core.h"
#include "pointing_proxy/proxy_server.h"
#include "pointing_proxy/testing/loopback_http_server.h"

namespace p2a::proxy {
namespace {

namespace v1 = point2act::v1;

// A backend that always answers `text`, for what the proxy does with any backend's answer.
class ScriptedBackend : public PointingBackend {
 public:
  explicit ScriptedBackend(std::string text) : text_(std::move(text)) {}
  std::string_view name() const override { return "scripted"; }
  const std::vector<ModelInfo>& models() const override { return models_; }
  absl::StatusOr<std::string> Ask(const PointingQuery&, absl::Time) override { return text_; }

 private:
  const std::string text_;
  const std::vector<ModelInfo> models_ = {{"scripted", PointFormat::kMolmo, "http://scripted:80"}};
};

std::unique_ptr<PointingBackend> OpenAiTo(const std::string& url) {
  OpenAiModel model;
  model.name = "molmo-7b";
  model.base_url = url;
  model.prompt_template = "Point to {prompt}.";
  return OpenAiBackend::Create({model}).value();
}

// A proxy on a free loopback port over `backend`, no retries, and a client of it.
struct Proxy {
  explicit Proxy(std::unique_ptr<PointingBackend> backend) {
    CoreOptions core;
    core.retries = 0;
    core.timeout = absl::Seconds(10);
    ServerOptions options;
    options.listen = "127.0.0.1:0";
    options.workers = 2;
    server = ProxyServer::Start(options, std::make_unique<PointingCore>(std::move(backend), core))
                 .value();
    stub = v1::Pointing::NewStub(grpc::CreateChannel("127.0.0.1:" + std::to_string(server->port()),
                                                     grpc::InsecureChannelCredentials()));
  }

  grpc::Status Point(const std::string& image, v1::PointResponse* response) {
    v1::PointRequest request;
    request.set_image(image);
    request.set_prompt("the red mug");
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
    return stub->Point(&context, request, response);
  }

  std::unique_ptr<ProxyServer> server;
  std::unique_ptr<v1::Pointing::Stub> stub;
};

std::string SmallPng() {
  return EncodeColor(cv::Mat(36, 64, CV_8UC3, cv::Scalar(40, 120, 200)), ImageFormat::kPng).value();
}

int64_t PeakRssBytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return int64_t{usage.ru_maxrss} * 1024;
}

void AppendChunk(std::string* png, const std::string& type, const std::string& data) {
  const auto be32 = [png](uint32_t v) {
    for (int shift = 24; shift >= 0; shift -= 8) png->push_back(static_cast<char>(v >> shift));
  };
  be32(static_cast<uint32_t>(data.size()));
  const std::string body = type + data;
  png->append(body);
  be32(static_cast<uint32_t>(
      crc32(0, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size()))));
}

// A valid PNG of side x side black pixels, 16-bit RGB: 6 bytes a pixel decoded, about a
// thousandth of that compressed. Rows are deflated one at a time, so making it costs no memory.
std::string PngBomb(int side) {
  std::string png("\x89PNG\r\n\x1a\n", 8);
  std::string ihdr;
  for (int i = 0; i < 2; ++i) {  // width, height
    for (int shift = 24; shift >= 0; shift -= 8) ihdr.push_back(static_cast<char>(side >> shift));
  }
  ihdr += std::string("\x10\x02\0\0\0", 5);  // 16 bits, RGB, deflate, no filter, no interlace
  AppendChunk(&png, "IHDR", ihdr);

  z_stream z{};
  EXPECT_EQ(deflateInit(&z, Z_BEST_COMPRESSION), Z_OK);
  std::vector<Bytef> row(1 + size_t{6} * side, 0);  // filter byte 0, then black samples
  std::string idat;
  std::vector<Bytef> out(1 << 16);
  for (int y = 0; y < side; ++y) {
    z.next_in = row.data();
    z.avail_in = static_cast<uInt>(row.size());
    const int flush = y + 1 == side ? Z_FINISH : Z_NO_FLUSH;
    do {
      z.next_out = out.data();
      z.avail_out = static_cast<uInt>(out.size());
      deflate(&z, flush);
      idat.append(reinterpret_cast<const char*>(out.data()), out.size() - z.avail_out);
    } while (z.avail_out == 0);
  }
  deflateEnd(&z);
  AppendChunk(&png, "IDAT", idat);
  AppendChunk(&png, "IEND", "");
  return png;
}

// Attack: the MLLM host answered with a Latin-1 error page (HTTP 502); the proxy quoted it into
// its status, which clients could not read. And an answer that is not UTF-8 went into raw_text,
// making the whole PointResponse unparsable.
TEST(ProxyAttacks, HostTextThatIsNotUtf8ReachesClientsAsValidUtf8) {
  std::string page = "<html><h1>502 Bad Gateway</h1>";
  for (int i = 0; i < 500; ++i)
    page +=
        "passerelle ferm\xe9"
        "e ";
  testing::LoopbackHttpServer host([&page](const testing::HttpRequest&) {
    return testing::HttpResponse{502, page, "text/html; charset=iso-8859-1"};
  });
  Proxy proxy(OpenAiTo(host.url()));
  v1::PointResponse response;
  const grpc::Status failed = proxy.Point(SmallPng(), &response);
  EXPECT_EQ(failed.error_code(), grpc::StatusCode::UNAVAILABLE) << failed.error_message();
  EXPECT_TRUE(absl::StrContains(failed.error_message(), "HTTP 502")) << failed.error_message();
  EXPECT_EQ(FirstInvalidUtf8(failed.error_message()), std::nullopt) << failed.error_message();
  EXPECT_LE(failed.error_message().size(), 1024u + 3);

  Proxy scripted(std::make_unique<ScriptedBackend>(
      "<point x=\"25\" y=\"75\" alt=\"caf\xe9\">caf\xe9</point>"));
  const grpc::Status answered = scripted.Point(SmallPng(), &response);
  ASSERT_TRUE(answered.ok()) << answered.error_message();
  EXPECT_EQ(response.raw_text(), "<point x=\"25\" y=\"75\" alt=\"caf\uFFFD\">caf\uFFFD</point>");
  EXPECT_EQ(response.points_size(), 1);
}

// Attack: the proxy read the host's reply without limit (6 GB for three 3 GB replies). Here a
// host streams 24 MiB without a Content-Length, three times the default limit of 8 MiB.
TEST(ProxyAttacks, AHostsOversizedReplyIsAbortedAtTheLimit) {
  const std::string flood =
      "{\"choices\": [{\"message\": {\"content\": \"" + std::string(24 << 20, 'a') + "\"}}]}";
  testing::LoopbackHttpServer host([&flood](const testing::HttpRequest&) {
    testing::HttpResponse response{200, flood};
    response.content_length = false;
    return response;
  });
  Proxy proxy(OpenAiTo(host.url()));
  v1::PointResponse response;
  const grpc::Status status = proxy.Point(SmallPng(), &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << status.error_message();
  EXPECT_TRUE(absl::StrContains(status.error_message(), host.url() + "/v1/chat/completions"))
      << status.error_message();
  EXPECT_TRUE(absl::StrContains(status.error_message(), "max_reply_bytes (8388608 bytes)"))
      << status.error_message();
}

// Attack: a 522 KB PNG declaring 8192x8192 at 16 bits cost the proxy 855 MB to decode. It is
// refused from its header: at once, with no allocation of its size, naming what it declares.
TEST(ProxyAttacks, APngBombIsRefusedBeforeDecoding) {
  const std::string bomb = PngBomb(8192);
  ASSERT_LT(bomb.size(), size_t{1} << 20);  // small enough for any request limit
  ASSERT_EQ(ImageSizeFromHeader(bomb), std::make_pair(8192, 8192));

  const int64_t rss_before = PeakRssBytes();
  const absl::Time start = absl::Now();
  const absl::Status refused = DecodeColor(bomb).status();
  const absl::Duration took = absl::Now() - start;
  EXPECT_EQ(refused.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(refused.message(),
                                "declares 8192x8192 16-bit RGB, 402653184 "
                                "bytes decoded, beyond the budget of 67108864"))
      << refused;
  EXPECT_LT(took, absl::Milliseconds(100));  // decoding 400 MB takes seconds
  EXPECT_LT(PeakRssBytes() - rss_before, int64_t{16} << 20);

  Proxy proxy(std::make_unique<ScriptedBackend>("<point x=\"25\" y=\"75\" alt=\"a\">a</point>"));
  v1::PointResponse response;
  const grpc::Status status = proxy.Point(bomb, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message();
  EXPECT_TRUE(absl::StartsWith(status.error_message(), "image:")) << status.error_message();
  EXPECT_TRUE(absl::StrContains(status.error_message(), "declares 8192x8192"))
      << status.error_message();
  EXPECT_LT(PeakRssBytes() - rss_before, int64_t{64} << 20);

  // A 16-bit RGB PNG is not depth: IMREAD_ANYDEPTH would have read it as grey.
  std::vector<uchar> rgb16;
  ASSERT_TRUE(cv::imencode(".png", cv::Mat(36, 64, CV_16UC3, cv::Scalar(1, 2, 3)), rgb16));
  const absl::Status depth = DecodeDepthPng(std::string(rgb16.begin(), rgb16.end())).status();
  EXPECT_EQ(depth.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(depth.message(), "declares 64x36 16-bit RGB")) << depth;
}

// Attack: two proxies started on one port both served (gRPC's SO_REUSEPORT), and clients reached
// the stale one at random. The second must fail to start, naming the address.
TEST(ProxyAttacks, ASecondProxyOnTheSamePortFailsToStart) {
  Proxy first(std::make_unique<ScriptedBackend>("<point x=\"25\" y=\"75\" alt=\"a\">a</point>"));
  ServerOptions options;
  options.listen = "127.0.0.1:" + std::to_string(first.server->port());
  options.workers = 1;
  const absl::StatusOr<std::unique_ptr<ProxyServer>> second = ProxyServer::Start(
      options,
      std::make_unique<PointingCore>(std::make_unique<ScriptedBackend>("[]"), CoreOptions()));
  ASSERT_FALSE(second.ok()) << "a second proxy serves on " << options.listen;
  EXPECT_EQ(second.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_TRUE(absl::StrContains(second.status().message(), options.listen)) << second.status();

  v1::PointResponse response;  // the first still answers
  EXPECT_TRUE(first.Point(SmallPng(), &response).ok());
}

}  // namespace
}  // namespace p2a::proxy
