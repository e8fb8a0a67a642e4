#include "pointing_proxy/openai_backend.h"

#include <gtest/gtest.h>

#include <atomic>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <thread>

#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/synchronization/mutex.h"
#include "common/io/image_codec.h"
#include "common/util/utf8.h"
#include "pointing_proxy/pointing_core.h"
#include "pointing_proxy/testing/loopback_http_server.h"

namespace p2a::proxy {
namespace {

using nlohmann::json;

json Completion(const json& content) {
  return {{"id", "chatcmpl-1"},
          {"object", "chat.completion"},
          {"choices", json::array({{{"index", 0},
                                    {"finish_reason", "stop"},
                                    {"message", {{"role", "assistant"}, {"content", content}}}}})}};
}

// A fake OpenAI-compatible host on loopback. The requested model's name picks the behaviour:
// an answer in one point format, or a failure of one kind.
class FakeOpenAiHost {
 public:
  FakeOpenAiHost() : server_([this](const testing::HttpRequest& r) { return Handle(r); }) {}

  std::string url() const { return server_.url(); }
  int requests() const { return requests_; }
  json last_body() const {
    absl::MutexLock lock(&mu_);
    return last_body_;
  }
  std::string last_authorization() const {
    absl::MutexLock lock(&mu_);
    return last_authorization_;
  }
  // The path of the last request, whatever it was.
  std::string last_path() const {
    absl::MutexLock lock(&mu_);
    return last_path_;
  }

 private:
  testing::HttpResponse Handle(const testing::HttpRequest& req) {
    {
      absl::MutexLock lock(&mu_);
      last_path_ = req.path;
    }
    if (req.method != "POST" || req.path != "/v1/chat/completions") {
      return {404, R"({"error": {"message": "no such endpoint"}})"};
    }
    const int n = ++requests_;
    const json body = json::parse(req.body, nullptr, false);
    {
      absl::MutexLock lock(&mu_);
      last_body_ = body;
      const auto it = req.headers.find("authorization");
      last_authorization_ = it == req.headers.end() ? "" : it->second;
    }
    const std::string model = body.is_object() ? body.value("model", "") : "";
    if (model == "molmo-7b") {
      return {200, Completion(R"( <point x="61.5" y="47.7" alt="mug">mug</point>)").dump()};
    }
    if (model == "Molmo2-8B") {
      return {200, Completion(R"(<points coords="1 1 900 700 2 950 720">mugs</points>)").dump()};
    }
    if (model == "robopoint-v1") return {200, Completion("[(0.51, 0.35), (0.6, 0.4)]").dump()};
    if (model == "gemini-2.5-flash") {  // some servers send the content as parts
      return {200, Completion(json::array({{{"type", "text"},
                                            {"text",
                                             "```json\n[{\"point\": [470, 615], "
                                             "\"label\": \"mug\"}]\n```"}}}))
                       .dump()};
    }
    if (model == "Qwen/Qwen2.5-VL-7B-Instruct") {  // pixels of the image after its resize
      return {200,
              Completion("```json\n[\n\t{\"point_2d\": [77, 189], \"label\": \"the red mug\"}\n]"
                         "\n```")
                  .dump()};
    }
    if (model == "malformed") return {200, "{\"choices\": ["};
    if (model == "garbled-points") return {200, Completion(R"(<point x="61.5" y=)").dump()};
    if (model == "empty") return {200, Completion("").dump()};
    if (model == "slow") {
      std::this_thread::sleep_for(std::chrono::milliseconds(700));
      return {200, Completion("There are none.").dump()};
    }
    if (model == "refusing") {
      json refusal = Completion(nullptr);
      refusal["choices"][0]["message"]["refusal"] = "I can't help with that.";
      return {200, refusal.dump()};
    }
    if (model == "flaky") {  // two 503s, then an answer
      if (n <= 2) return {503, R"({"error": {"message": "warming up"}})"};
      return {200, Completion(R"(<point x="10" y="20" alt="a">a</point>)").dump()};
    }
    if (model == "broken") return {500, R"({"error": {"message": "CUDA out of memory"}})"};
    if (model == "latin1-502") {  // a gateway's error page in Latin-1
      return {502, "<html><body><h1>502 Bad Gateway</h1>caf\xe9 ferm\xe9</body></html>",
              "text/html; charset=iso-8859-1"};
    }
    if (model == "latin1-200") return {200, "r\xe9ponse \xff\xfe"};
    if (model == "long-error") {
      return {500, json{{"error", {{"message", std::string(100000, 'x')}}}}.dump()};
    }
    if (model == "flood" || model == "flood-streamed") {  // 3 MiB, with and without a length
      testing::HttpResponse flood{200, Completion(std::string(3 << 20, 'a')).dump()};
      flood.content_length = model == "flood";
      return flood;
    }
    if (model == "rate-limited") return {429, R"({"error": {"message": "slow down"}})"};
    return {404, R"({"error": {"message": "The model does not exist."}})"};
  }

  std::atomic<int> requests_ = 0;
  mutable absl::Mutex mu_;
  json last_body_;
  std::string last_authorization_;
  std::string last_path_;
  testing::LoopbackHttpServer server_;  // last: it stops before the state its handler uses
};

std::string TestImage(int width, int height) {
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(40, 120, 200));
  return EncodeColor(image, ImageFormat::kPng).value();
}

PointingQuery Query(const std::string& model, int width = 64, int height = 36) {
  PointingQuery q;
  q.image = TestImage(width, height);
  q.width = width;
  q.height = height;
  q.prompt = "the red mug";
  q.model = model;
  return q;
}

class OpenAiBackendTest : public ::testing::Test {
 protected:
  // A core over one backend serving `models` of the fake host, formats guessed from the names.
  std::unique_ptr<PointingCore> MakeCore(const std::vector<std::string>& models,
                                         CoreOptions options = FastOptions(),
                                         int max_image_side = 0,
                                         OpenAiOptions backend_options = {}) {
    std::vector<OpenAiModel> configs;
    for (const std::string& name : models) {
      OpenAiModel m;
      m.name = name;
      m.base_url = host_.url() + "/";
      m.format = GuessPointFormat(name);
      m.prompt_template = DefaultPromptTemplate(m.format);
      m.api_key = "secret";
      m.max_image_side = max_image_side;
      configs.push_back(m);
    }
    return std::make_unique<PointingCore>(OpenAiBackend::Create(configs, backend_options).value(),
                                          options);
  }
  static OpenAiModel Model(const std::string& name, const std::string& base_url) {
    OpenAiModel m;
    m.name = name;
    m.base_url = base_url;
    m.format = GuessPointFormat(name);
    m.prompt_template = DefaultPromptTemplate(m.format);
    return m;
  }
  static CoreOptions FastOptions() {
    CoreOptions o;
    o.timeout = absl::Seconds(5);
    o.retries = 2;
    o.backoff = absl::Milliseconds(10);
    return o;
  }
  absl::StatusOr<PointResult> Ask(PointingCore& core, const PointingQuery& q) {
    return core.Point(q, absl::Now() + absl::Seconds(10), /*skip_cache=*/false);
  }

  FakeOpenAiHost host_;
};

TEST_F(OpenAiBackendTest, SendsAChatCompletionWithTheImageAsADataUrl) {
  auto core = MakeCore({"molmo-7b"});
  const PointingQuery q = Query("molmo-7b");
  ASSERT_TRUE(Ask(*core, q).ok());
  const json body = host_.last_body();
  EXPECT_EQ(body["model"], "molmo-7b");
  EXPECT_EQ(body["temperature"], 0);
  const json& content = body["messages"][0]["content"];
  EXPECT_EQ(body["messages"][0]["role"], "user");
  EXPECT_EQ(content[0]["text"], "Point to the red mug.");
  const std::string url = content[1]["image_url"]["url"];
  const std::string prefix = "data:image/png;base64,";
  ASSERT_TRUE(absl::StartsWith(url, prefix)) << url.substr(0, 40);
  std::string decoded;
  ASSERT_TRUE(absl::Base64Unescape(url.substr(prefix.size()), &decoded));
  EXPECT_EQ(decoded, q.image);
  EXPECT_EQ(host_.last_authorization(), "Bearer secret");
}

TEST_F(OpenAiBackendTest, ParsesEveryModelsFormat) {
  auto core = MakeCore({"molmo-7b", "Molmo2-8B", "robopoint-v1", "gemini-2.5-flash"});
  const std::vector<std::pair<std::string, std::vector<Eigen::Vector2d>>> cases = {
      {"molmo-7b", {{0.615, 0.477}}},
      {"Molmo2-8B", {{0.9, 0.7}, {0.95, 0.72}}},
      {"robopoint-v1", {{0.51, 0.35}, {0.6, 0.4}}},
      {"gemini-2.5-flash", {{0.615, 0.47}}},
  };
  for (const auto& [model, expected] : cases) {
    absl::StatusOr<PointResult> r = Ask(*core, Query(model));
    ASSERT_TRUE(r.ok()) << model << ": " << r.status();
    ASSERT_EQ(r->points.size(), expected.size()) << model;
    for (size_t i = 0; i < expected.size(); ++i) {
      EXPECT_NEAR(r->points[i].x(), expected[i].x(), 1e-12) << model;
      EXPECT_NEAR(r->points[i].y(), expected[i].y(), 1e-12) << model;
    }
    EXPECT_EQ(r->attempts, 1);
  }
  // The last request, Gemini's, was sent with the Gemini template, which asks for [y, x].
  EXPECT_TRUE(absl::StrContains(
      host_.last_body()["messages"][0]["content"][0]["text"].get<std::string>(), "[y, x]"));
}

TEST_F(OpenAiBackendTest, RepliesThatAreNotAnswersAreInternalErrors) {
  auto core = MakeCore({"malformed", "empty", "garbled-points"});
  for (const std::string model : {"malformed", "empty", "garbled-points"}) {
    absl::StatusOr<PointResult> r = Ask(*core, Query(model));
    ASSERT_FALSE(r.ok()) << model;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInternal) << model << ": " << r.status();
  }
  EXPECT_EQ(host_.requests(), 3);  // none retried
}

TEST_F(OpenAiBackendTest, ARefusalIsFailedPreconditionAndNotRetried) {
  auto core = MakeCore({"refusing"});
  absl::StatusOr<PointResult> r = Ask(*core, Query("refusing"));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(absl::StrContains(r.status().message(), "I can't help with that.")) << r.status();
  EXPECT_EQ(host_.requests(), 1);
}

TEST_F(OpenAiBackendTest, ServerErrorsAreRetriedAndCounted) {
  auto core = MakeCore({"flaky"});
  absl::StatusOr<PointResult> r = Ask(*core, Query("flaky"));
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->attempts, 3);
  EXPECT_EQ(host_.requests(), 3);
  EXPECT_NEAR(r->points.at(0).x(), 0.1, 1e-12);
}

TEST_F(OpenAiBackendTest, PersistentErrorsEndWithTheHostsMessage) {
  auto core = MakeCore({"broken", "rate-limited", "missing-model"});
  absl::StatusOr<PointResult> r = Ask(*core, Query("broken"));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_TRUE(absl::StrContains(r.status().message(), "HTTP 500")) << r.status();
  EXPECT_TRUE(absl::StrContains(r.status().message(), "CUDA out of memory")) << r.status();
  EXPECT_EQ(host_.requests(), 3);

  r = Ask(*core, Query("rate-limited"));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(host_.requests(), 6);

  r = Ask(*core, Query("missing-model"));  // 404: the host will not change its mind
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(absl::StrContains(r.status().message(), "The model does not exist.")) << r.status();
  EXPECT_EQ(host_.requests(), 7);
}

// Status messages end up in gRPC statuses and proto strings: what the host sends must arrive as
// valid UTF-8, and only its first few hundred bytes.
TEST_F(OpenAiBackendTest, HostTextIsQuotedShortAndAsValidUtf8) {
  CoreOptions o = FastOptions();
  o.retries = 0;
  auto core = MakeCore({"latin1-502", "latin1-200", "long-error"}, o);
  absl::StatusOr<PointResult> r = Ask(*core, Query("latin1-502"));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_TRUE(absl::StrContains(r.status().message(), "HTTP 502")) << r.status();
  EXPECT_TRUE(absl::StrContains(r.status().message(), "caf\uFFFD ferm\uFFFD")) << r.status();
  EXPECT_EQ(FirstInvalidUtf8(r.status().message()), std::nullopt) << r.status();

  r = Ask(*core, Query("latin1-200"));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInternal);
  EXPECT_TRUE(absl::StrContains(r.status().message(), "r\uFFFDponse")) << r.status();
  EXPECT_EQ(FirstInvalidUtf8(r.status().message()), std::nullopt) << r.status();

  r = Ask(*core, Query("long-error"));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_LT(r.status().message().size(), 400u) << r.status().message().size();
  EXPECT_TRUE(absl::EndsWith(r.status().message(), "xxx...")) << r.status();
}

// A host whose reply never ends must not take the proxy's memory: the transfer stops at the
// limit, whether the host announces its length or just streams.
TEST_F(OpenAiBackendTest, RepliesBeyondTheLimitAreAbortedNamingTheUrlAndTheLimit) {
  CoreOptions o = FastOptions();
  o.retries = 0;
  OpenAiOptions limits;
  limits.max_reply_bytes = 1 << 20;
  auto core = MakeCore({"flood", "flood-streamed", "molmo-7b"}, o, 0, limits);
  for (const std::string model : {"flood", "flood-streamed"}) {
    const absl::StatusOr<PointResult> r = Ask(*core, Query(model));
    EXPECT_EQ(r.status().code(), absl::StatusCode::kResourceExhausted) << model << r.status();
    EXPECT_TRUE(absl::StrContains(r.status().message(), host_.url() + "/v1/chat/completions"))
        << r.status();
    EXPECT_TRUE(absl::StrContains(r.status().message(), "max_reply_bytes (1048576 bytes)"))
        << r.status();
  }
  EXPECT_TRUE(Ask(*core, Query("molmo-7b")).ok());  // small replies pass

  OpenAiModel m;
  m.name = "molmo";
  m.base_url = host_.url();
  m.prompt_template = "{prompt}";
  limits.max_reply_bytes = 0;
  const absl::Status zero = OpenAiBackend::Create({m}, limits).status();
  EXPECT_TRUE(absl::StartsWith(zero.message(), "max_reply_bytes: 0")) << zero;
}

TEST_F(OpenAiBackendTest, ASlowHostTimesOut) {
  CoreOptions o = FastOptions();
  o.timeout = absl::Milliseconds(200);
  o.retries = 0;
  auto core = MakeCore({"slow"}, o);
  const absl::Time start = absl::Now();
  absl::StatusOr<PointResult> r = Ask(*core, Query("slow"));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kDeadlineExceeded) << r.status();
  EXPECT_LT(absl::Now() - start, absl::Milliseconds(600));
  EXPECT_GE(absl::Now() - start, absl::Milliseconds(190));
}

TEST_F(OpenAiBackendTest, AnUnreachableHostIsUnavailable) {
  OpenAiModel m;
  m.name = "molmo-7b";
  {
    FakeOpenAiHost gone;  // a port that was just free, and is closed again
    m.base_url = gone.url();
  }
  m.prompt_template = "Point to {prompt}.";
  CoreOptions o = FastOptions();
  o.retries = 1;
  PointingCore core(OpenAiBackend::Create({m}).value(), o);
  absl::StatusOr<PointResult> r = Ask(core, Query("molmo-7b"));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kUnavailable) << r.status();
  EXPECT_TRUE(absl::StrContains(r.status().message(), "attempt 2 of 2")) << r.status();
}

TEST_F(OpenAiBackendTest, ShrinksLargeImagesBeforeSending) {
  auto core = MakeCore({"molmo-7b"}, FastOptions(), /*max_image_side=*/80);
  ASSERT_TRUE(Ask(*core, Query("molmo-7b", 320, 180)).ok());
  const std::string url = host_.last_body()["messages"][0]["content"][1]["image_url"]["url"];
  const std::string prefix = "data:image/jpeg;base64,";
  ASSERT_TRUE(absl::StartsWith(url, prefix)) << url.substr(0, 40);
  std::string decoded;
  ASSERT_TRUE(absl::Base64Unescape(url.substr(prefix.size()), &decoded));
  const cv::Mat sent = DecodeColor(decoded).value();
  EXPECT_EQ(sent.cols, 80);
  EXPECT_EQ(sent.rows, 45);
}

// The base URL with or without the trailing /v1 of the OpenAI SDK's and vLLM's convention, and
// with or without a trailing slash: one /v1/chat/completions, at the host's own path.
TEST_F(OpenAiBackendTest, PostsToOneV1ChatCompletionsWithOrWithoutV1AndSlash) {
  for (const std::string suffix : {"", "/", "/v1", "/v1/"}) {
    PointingCore core(OpenAiBackend::Create({Model("molmo-7b", host_.url() + suffix)}).value(),
                      FastOptions());
    const absl::StatusOr<PointResult> r = Ask(core, Query("molmo-7b"));
    EXPECT_TRUE(r.ok()) << suffix << ": " << r.status();
    EXPECT_EQ(host_.last_path(), "/v1/chat/completions") << suffix;
  }
}

// Whatever fails (the connection, the time, the HTTP status, the body), the message names the
// whole URL posted to, path included, so that a wrong base URL shows.
TEST_F(OpenAiBackendTest, EveryHttpErrorNamesTheFullUrl) {
  CoreOptions o = FastOptions();
  o.retries = 0;
  o.timeout = absl::Milliseconds(200);
  const std::string url = host_.url() + "/v1/chat/completions";
  for (const std::string model : {"broken", "missing-model", "malformed", "empty", "slow"}) {
    PointingCore core(OpenAiBackend::Create({Model(model, host_.url() + "/v1/")}).value(), o);
    const absl::StatusOr<PointResult> r = Ask(core, Query(model));
    ASSERT_FALSE(r.ok()) << model;
    EXPECT_TRUE(absl::StrContains(r.status().message(), url)) << model << ": " << r.status();
  }
  std::string gone_url;
  OpenAiModel m = Model("molmo-7b", "");
  {
    FakeOpenAiHost gone;  // a port that was just free, and is closed again
    m.base_url = gone.url() + "/v1";
    gone_url = gone.url() + "/v1/chat/completions";
  }
  PointingCore core(OpenAiBackend::Create({m}).value(), o);
  const absl::StatusOr<PointResult> r = Ask(core, Query("molmo-7b"));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kUnavailable) << r.status();
  EXPECT_TRUE(absl::StrContains(r.status().message(), gone_url)) << r.status();
}

// Qwen2.5-VL answers in pixels of the image its processor made of the one sent (here shrunk by
// max_image_side): ModelImageSize is that size, and with it the answer parses to the points.
TEST_F(OpenAiBackendTest, QwenPixelsAreInTheSizeOfTheImageTheModelSaw) {
  OpenAiModel m = Model("Qwen/Qwen2.5-VL-7B-Instruct", host_.url() + "/v1");
  m.max_image_side = 320;
  std::unique_ptr<OpenAiBackend> backend = OpenAiBackend::Create({m}).value();
  const PointingQuery q = Query(m.name, 640, 480);
  const absl::StatusOr<std::string> answer = backend->Ask(q, absl::Now() + absl::Seconds(5));
  ASSERT_TRUE(answer.ok()) << answer.status();
  EXPECT_TRUE(absl::StrContains(
      host_.last_body()["messages"][0]["content"][0]["text"].get<std::string>(), "point_2d"));

  const std::string url = host_.last_body()["messages"][0]["content"][1]["image_url"]["url"];
  std::string decoded;
  ASSERT_TRUE(absl::Base64Unescape(url.substr(url.find(',') + 1), &decoded));
  const cv::Mat sent = DecodeColor(decoded).value();
  EXPECT_EQ(sent.cols, 320);
  EXPECT_EQ(sent.rows, 240);
  const ImageSize seen = backend->ModelImageSize(q);
  EXPECT_EQ(seen.width, 308);   // 320 / 28 = 11.4 -> 11 x 28
  EXPECT_EQ(seen.height, 252);  // 240 / 28 = 8.6 -> 9 x 28
  const absl::StatusOr<std::vector<Eigen::Vector2d>> points = ParsePoints(*answer, m.format, seen);
  ASSERT_TRUE(points.ok()) << points.status();
  ASSERT_EQ(points->size(), 1u);
  EXPECT_NEAR(points->at(0).x(), 0.25, 1e-12);
  EXPECT_NEAR(points->at(0).y(), 0.75, 1e-12);

  // Other formats are normalised already: their size is the one sent.
  OpenAiModel molmo = Model("molmo-7b", host_.url());
  molmo.max_image_side = 320;
  const ImageSize molmo_seen =
      OpenAiBackend::Create({molmo}).value()->ModelImageSize(Query("molmo-7b", 640, 480));
  EXPECT_EQ(molmo_seen.width, 320);
  EXPECT_EQ(molmo_seen.height, 240);
}

TEST(OpenAiConfig, ChatCompletionsUrlHasOneV1) {
  for (const char* base : {"http://gpu1:8000", "http://gpu1:8000/", "http://gpu1:8000/v1",
                           "http://gpu1:8000/v1/", "http://gpu1:8000//v1//"}) {
    EXPECT_EQ(ChatCompletionsUrl(base), "http://gpu1:8000/v1/chat/completions") << base;
  }
  // A gateway's prefix stays.
  EXPECT_EQ(ChatCompletionsUrl("https://gw.example.com/openai"),
            "https://gw.example.com/openai/v1/chat/completions");
  EXPECT_EQ(ChatCompletionsUrl("https://gw.example.com/openai/v1/"),
            "https://gw.example.com/openai/v1/chat/completions");
  // Only a whole trailing "v1" segment of the path is the version.
  EXPECT_EQ(ChatCompletionsUrl("http://v1"), "http://v1/v1/chat/completions");
  EXPECT_EQ(ChatCompletionsUrl("http://gpu1:8000/apiv1"),
            "http://gpu1:8000/apiv1/v1/chat/completions");
}

TEST(OpenAiConfig, HostsFormatsTemplatesAndBadModels) {
  EXPECT_EQ(HostOfUrl("http://GPU1:8000/prefix").value(), "http://gpu1:8000");
  EXPECT_EQ(HostOfUrl("https://api.example.com").value(), "https://api.example.com:443");
  EXPECT_EQ(HostOfUrl("ftp://x").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(HostOfUrl("http://").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(HostOfUrl("http://[::1]:8000/v1").value(), "http://[::1]:8000");
  EXPECT_EQ(HostOfUrl("http://[::1]/v1").value(), "http://[::1]:80");
  // An empty, non-numeric or out-of-range port is an error that names the URL and the port.
  for (const char* bad : {"http://gpu1:/v1", "http://gpu1:", "http://gpu1:80a", "http://gpu1:0",
                          "http://gpu1:70000", "http://gpu1:+80"}) {
    const absl::Status status = HostOfUrl(bad).status();
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_TRUE(absl::StrContains(status.message(), bad)) << status;
    EXPECT_TRUE(absl::StrContains(status.message(), "port")) << status;
  }
  EXPECT_EQ(GuessPointFormat("allenai/Molmo-7B-D-0924"), PointFormat::kMolmo);
  EXPECT_EQ(GuessPointFormat("allenai/Molmo2-8B"), PointFormat::kMolmo2);
  EXPECT_EQ(GuessPointFormat("wentao-yuan/robopoint-v1-vicuna-v1.5-13b"), PointFormat::kRoboPoint);
  EXPECT_EQ(GuessPointFormat("gemini-2.5-flash"), PointFormat::kGemini);
  EXPECT_EQ(GuessPointFormat("Qwen/Qwen2.5-VL-7B-Instruct"), PointFormat::kQwen25Vl);
  EXPECT_EQ(GuessPointFormat("qwen2_5_vl_3b"), PointFormat::kQwen25Vl);
  EXPECT_EQ(GuessPointFormat("Qwen/Qwen2.5-7B-Instruct"), PointFormat::kMolmo);  // no VL
  EXPECT_EQ(RenderPrompt("Point to {prompt}. ({prompt})", "the cap"),
            "Point to the cap. (the cap)");

  OpenAiModel m;
  m.name = "molmo";
  m.base_url = "gpu1:8000";
  m.prompt_template = "{prompt}";
  absl::Status s = OpenAiBackend::Create({m}).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(s.message(), "models[0] (molmo).base_url")) << s;
  m.base_url = "http://gpu1:8000";
  m.prompt_template = "Point to the mug.";
  s = OpenAiBackend::Create({m}).status();
  EXPECT_TRUE(absl::StrContains(s.message(), "prompt_template")) << s;
}

// The reply parsers on their own, as fuzz/openai_reply_fuzzer calls them.
TEST(OpenAiReplies, AnswersRefusalsAndErrors) {
  EXPECT_EQ(ChatCompletionAnswer(Completion("[(0.5, 0.25)]").dump()).value(), "[(0.5, 0.25)]");
  const json parts = json::array(
      {{{"type", "text"}, {"text", "[(0.5, "}}, {{"type", "text"}, {"text", "0.25)]"}}});
  EXPECT_EQ(ChatCompletionAnswer(Completion(parts).dump()).value(), "[(0.5, 0.25)]");
  EXPECT_EQ(ChatCompletionAnswer(Completion(" \n").dump()).status().code(),
            absl::StatusCode::kInternal);
  EXPECT_EQ(ChatCompletionAnswer("{\"choices\": []}").status().code(), absl::StatusCode::kInternal);
  json refused = Completion(nullptr);
  refused["choices"][0]["message"]["refusal"] = "no";
  EXPECT_EQ(ChatCompletionAnswer(refused.dump()).status().code(),
            absl::StatusCode::kFailedPrecondition);

  const absl::Status error = HttpErrorStatus(503, R"({"error": {"message": "loading the model"}})");
  EXPECT_EQ(error.code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(error.message(), "HTTP 503 from the MLLM host: loading the model");
  EXPECT_EQ(HttpErrorStatus(503, "busy", "http://gpu1:8000/v1/chat/completions").message(),
            "HTTP 503 from POST http://gpu1:8000/v1/chat/completions: busy");
  EXPECT_EQ(HttpErrorStatus(429, "slow down").code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(HttpErrorStatus(408, "").code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_EQ(HttpErrorStatus(404, "not found").code(), absl::StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace p2a::proxy
