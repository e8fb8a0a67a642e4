#include "pointing_proxy/openai_backend.h"

#include <curl/curl.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_replace.h"
#include "common/io/image_codec.h"
#include "pointing_proxy/pointing_core.h"

namespace p2a::proxy {
namespace {

using nlohmann::json;

std::string Lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return out;
}

// The start of the host's text for messages: short, and valid UTF-8 whatever the host sent (a
// Latin-1 error page would make the status unreadable to clients).
std::string Excerpt(std::string_view text) {
  return SafeText(absl::string_view(text.data(), text.size()), 200);
}

std::string MimeType(std::string_view bytes) {
  return bytes.substr(0, 4) == "\x89PNG" ? "image/png" : "image/jpeg";
}

// The reply as read, up to a limit.
struct ReplySink {
  std::string body;
  int64_t limit = 0;
  bool over_limit = false;
};

// Returning less than given makes curl abort the transfer (CURLE_WRITE_ERROR).
size_t AppendBody(char* data, size_t size, size_t count, void* out) {
  auto* sink = static_cast<ReplySink*>(out);
  const size_t n = size * count;
  if (static_cast<int64_t>(sink->body.size() + n) > sink->limit) {
    sink->over_limit = true;
    return 0;
  }
  sink->body.append(data, n);
  return n;
}

// The image as sent: shrunk to SentImageSize as JPEG when larger, else as received.
absl::StatusOr<std::string> ImageToSend(const PointingQuery& query, int max_side) {
  const ImageSize sent = SentImageSize(query.width, query.height, max_side);
  if (sent.width == query.width && sent.height == query.height) return query.image;
  // The proxy's edge decoded it within its own limits, which may exceed the decoder's defaults.
  absl::StatusOr<cv::Mat> image =
      DecodeColor(query.image, std::max(query.width, query.height), INT64_MAX);
  if (!image.ok()) return image.status();
  cv::Mat small;
  cv::resize(*image, small, cv::Size(sent.width, sent.height), 0, 0, cv::INTER_AREA);
  return EncodeColor(small, ImageFormat::kJpeg, 90);
}

// `status` with "POST <url>: " before its message: which endpoint failed, whatever failed.
absl::Status AtUrl(const absl::Status& status, std::string_view url) {
  return absl::Status(status.code(), absl::StrFormat("POST %s: %s", url, status.message()));
}

std::string RequestBody(const OpenAiModel& model, const std::string& prompt,
                        const std::string& image) {
  const std::string url =
      absl::StrFormat("data:%s;base64,%s", MimeType(image), absl::Base64Escape(image));
  const json body = {
      {"model", model.name},
      {"max_tokens", model.max_tokens},
      {"temperature", 0},
      {"messages",
       json::array(
           {{{"role", "user"},
             {"content", json::array({{{"type", "text"}, {"text", prompt}},
                                      {{"type", "image_url"}, {"image_url", {{"url", url}}}}})}}})},
  };
  return body.dump();
}

void InitCurlOnce() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

}  // namespace

absl::Status HttpErrorStatus(long status, std::string_view body) {
  return HttpErrorStatus(status, body, "");
}

absl::Status HttpErrorStatus(long status, std::string_view body, std::string_view url) {
  std::string detail = Excerpt(body);
  const json reply = json::parse(body, nullptr, /*allow_exceptions=*/false);
  if (reply.is_object() && reply.contains("error")) {
    const json& error = reply["error"];
    if (error.is_object() && error.contains("message") && error["message"].is_string()) {
      detail = Excerpt(error["message"].get<std::string>());
    } else if (error.is_string()) {
      detail = Excerpt(error.get<std::string>());
    }
  }
  const std::string message = absl::StrFormat(
      "HTTP %d from %s: %s", status,
      url.empty() ? std::string("the MLLM host") : "POST " + std::string(url), detail);
  if (status == 429) return absl::ResourceExhaustedError(message);
  if (status == 408) return absl::DeadlineExceededError(message);
  if (status >= 500) return absl::UnavailableError(message);
  return absl::FailedPreconditionError(message);
}

absl::StatusOr<std::string> ChatCompletionAnswer(std::string_view body) {
  const json reply = json::parse(body, nullptr, /*allow_exceptions=*/false);
  if (!reply.is_object() || !reply.contains("choices") || !reply["choices"].is_array() ||
      reply["choices"].empty() || !reply["choices"][0].is_object() ||
      !reply["choices"][0].contains("message") || !reply["choices"][0]["message"].is_object()) {
    return absl::InternalError(absl::StrFormat(
        "the MLLM host's reply is not a chat completion with choices[0].message: %s",
        Excerpt(body)));
  }
  const json& choice = reply["choices"][0];
  const json& message = choice["message"];
  if (message.contains("refusal") && message["refusal"].is_string()) {
    return absl::FailedPreconditionError(
        absl::StrFormat("the model refused: %s", Excerpt(message["refusal"].get<std::string>())));
  }
  if (choice.contains("finish_reason") && choice["finish_reason"] == "content_filter") {
    return absl::FailedPreconditionError("the model refused: its content filter stopped it");
  }
  std::string text;
  const json content = message.contains("content") ? message["content"] : json();
  if (content.is_string()) {
    text = content.get<std::string>();
  } else if (content.is_array()) {  // some servers answer in parts
    for (const json& part : content) {
      if (part.is_object() && part.contains("text") && part["text"].is_string()) {
        text += part["text"].get<std::string>();
      }
    }
  }
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) {
    return absl::InternalError(absl::StrFormat(
        "the model's answer (choices[0].message.content) is empty: %s", Excerpt(body)));
  }
  return text;
}

PointFormat GuessPointFormat(std::string_view model_name) {
  const std::string name = Lower(model_name);
  if (absl::StrContains(name, "molmo2")) return PointFormat::kMolmo2;
  if (absl::StrContains(name, "robopoint")) return PointFormat::kRoboPoint;
  if (absl::StrContains(name, "gemini")) return PointFormat::kGemini;
  if (absl::StrContains(name, "qwen2.5-vl") || absl::StrContains(name, "qwen2_5_vl")) {
    return PointFormat::kQwen25Vl;
  }
  return PointFormat::kMolmo;
}

std::string DefaultPromptTemplate(PointFormat format) {
  switch (format) {
    case PointFormat::kMolmo:
    case PointFormat::kMolmo2:
      return "Point to {prompt}.";
    case PointFormat::kRoboPoint:
      return "Locate {prompt} in the image. Your answer should be formatted as a list of tuples, "
             "i.e. [(x1, y1), (x2, y2), ...], where each tuple contains the x and y coordinates "
             "of a point satisfying the conditions above. The coordinates should be between 0 "
             "and 1, indicating the normalized pixel locations of the points in the image.";
    case PointFormat::kGemini:
      return "Point to {prompt} in the image. Answer with JSON only, in the format "
             "[{\"point\": [y, x], \"label\": \"<label>\"}, ...], the points in [y, x] order "
             "normalized to 0-1000. Answer [] if it is not in the image.";
    case PointFormat::kQwen25Vl:
      return "Point to {prompt} in the image. Answer with JSON only, in the format "
             "[{\"point_2d\": [x, y], \"label\": \"<label>\"}, ...], x and y in pixels. "
             "Answer [] if it is not in the image.";
  }
  return "{prompt}";
}

std::string RenderPrompt(std::string_view prompt_template, std::string_view prompt) {
  return absl::StrReplaceAll(std::string(prompt_template), {{"{prompt}", std::string(prompt)}});
}

absl::StatusOr<std::string> HostOfUrl(std::string_view base_url) {
  const std::string url(base_url);
  const size_t scheme_end = url.find("://");
  const std::string scheme =
      scheme_end == std::string::npos ? "" : Lower(url.substr(0, scheme_end));
  if (scheme != "http" && scheme != "https") {
    return absl::InvalidArgumentError(
        absl::StrFormat("base_url: \"%s\" is not an http:// or https:// URL", base_url));
  }
  const size_t host_start = scheme_end + 3;
  const std::string authority = url.substr(host_start, url.find('/', host_start) - host_start);
  if (authority.empty() || authority.front() == ':') {
    return absl::InvalidArgumentError(absl::StrFormat("base_url: \"%s\" has no host", base_url));
  }
  // The port follows the last ':' outside an IPv6 literal's brackets.
  const size_t colon = authority.rfind(':');
  const bool has_port = colon != std::string::npos &&
                        (authority.find(']') == std::string::npos || colon > authority.rfind(']'));
  if (has_port) {
    const std::string port = authority.substr(colon + 1);
    int number = 0;
    if (port.empty() || port.find_first_not_of("0123456789") != std::string::npos ||
        !absl::SimpleAtoi(port, &number) || number < 1 || number > 65535) {
      return absl::InvalidArgumentError(
          absl::StrFormat("base_url: \"%s\" has port \"%s\"; give a number in [1, 65535] or no ':'",
                          base_url, port));
    }
  }
  return absl::StrFormat("%s://%s%s", scheme, Lower(authority),
                         has_port ? "" : (scheme == "https" ? ":443" : ":80"));
}

std::string ChatCompletionsUrl(std::string_view base_url) {
  std::string_view base = base_url;
  while (!base.empty() && base.back() == '/') base.remove_suffix(1);
  // The OpenAI SDK's and vLLM's base URLs end in /v1; this proxy's end before it. Only in the
  // path: "http://v1" is a host called v1.
  const size_t scheme_end = base.find("://");
  const size_t path_start =
      base.find('/', scheme_end == std::string_view::npos ? 0 : scheme_end + 3);
  if (path_start != std::string_view::npos && base.size() >= path_start + 3 &&
      base.substr(base.size() - 3) == "/v1") {
    base.remove_suffix(3);
  }
  while (!base.empty() && base.back() == '/') base.remove_suffix(1);
  return std::string(base) + "/v1/chat/completions";
}

ImageSize SentImageSize(int width, int height, int max_side) {
  if (max_side <= 0 || std::max(width, height) <= max_side) return {width, height};
  const double scale = static_cast<double>(max_side) / std::max(width, height);
  return {std::max(1, static_cast<int>(width * scale + 0.5)),
          std::max(1, static_cast<int>(height * scale + 0.5))};
}

absl::StatusOr<std::unique_ptr<OpenAiBackend>> OpenAiBackend::Create(
    std::vector<OpenAiModel> models, OpenAiOptions options) {
  if (models.empty()) return absl::InvalidArgumentError("models: the openai backend needs one");
  if (options.max_reply_bytes < 1) {
    return absl::InvalidArgumentError(
        absl::StrFormat("max_reply_bytes: %d must be positive", options.max_reply_bytes));
  }
  std::vector<ModelInfo> infos;
  for (size_t i = 0; i < models.size(); ++i) {
    OpenAiModel& m = models[i];
    if (m.name.empty()) {
      return absl::InvalidArgumentError(absl::StrFormat("models[%d].name: empty", i));
    }
    absl::StatusOr<std::string> host = HostOfUrl(m.base_url);
    if (!host.ok()) {
      return absl::InvalidArgumentError(
          absl::StrFormat("models[%d] (%s).%s", i, m.name, host.status().message()));
    }
    if (!absl::StrContains(m.prompt_template, "{prompt}")) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "models[%d] (%s).prompt_template: \"%s\" has no {prompt}", i, m.name, m.prompt_template));
    }
    infos.push_back(ModelInfo{m.name, m.format, *host});
  }
  InitCurlOnce();
  return std::unique_ptr<OpenAiBackend>(
      new OpenAiBackend(std::move(models), std::move(infos), options));
}

OpenAiBackend::OpenAiBackend(std::vector<OpenAiModel> models, std::vector<ModelInfo> infos,
                             OpenAiOptions options)
    : models_(std::move(models)), infos_(std::move(infos)), options_(options) {}

const OpenAiModel& OpenAiBackend::ModelNamed(const std::string& name) const {
  for (const OpenAiModel& m : models_) {
    if (m.name == name) return m;
  }
  return models_.front();  // the core resolved the name: not reached
}

ImageSize OpenAiBackend::ModelImageSize(const PointingQuery& query) const {
  const OpenAiModel& model = ModelNamed(query.model);
  const ImageSize sent = SentImageSize(query.width, query.height, model.max_image_side);
  return model.format == PointFormat::kQwen25Vl ? Qwen25VlInputSize(sent) : sent;
}

absl::StatusOr<std::string> OpenAiBackend::Ask(const PointingQuery& query, absl::Time deadline) {
  const OpenAiModel& model = ModelNamed(query.model);
  absl::StatusOr<std::string> image = ImageToSend(query, model.max_image_side);
  if (!image.ok()) return image.status();
  const std::string body =
      RequestBody(model, RenderPrompt(model.prompt_template, query.prompt), *image);
  const long timeout_ms = std::max<long>(1, absl::ToInt64Milliseconds(deadline - absl::Now()));

  CURL* curl = curl_easy_init();
  if (curl == nullptr) return absl::InternalError("curl_easy_init failed");
  curl_slist* headers = curl_slist_append(nullptr, "Content-Type: application/json");
  // No "Expect: 100-continue" round trip before the body: the host takes every request.
  headers = curl_slist_append(headers, "Expect:");
  if (!model.api_key.empty()) {
    headers = curl_slist_append(headers, ("Authorization: Bearer " + model.api_key).c_str());
  }
  const std::string url = ChatCompletionsUrl(model.base_url);
  ReplySink reply;
  reply.limit = options_.max_reply_bytes;
  char error[CURL_ERROR_SIZE] = "";
  curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
  curl_easy_setopt(curl, CURLOPT_HTTPHEADER, headers);
  curl_easy_setopt(curl, CURLOPT_POSTFIELDS, body.data());
  curl_easy_setopt(curl, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(body.size()));
  curl_easy_setopt(curl, CURLOPT_TIMEOUT_MS, timeout_ms);
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);  // timeouts without SIGALRM: many threads call
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, AppendBody);
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &reply);
  // A Content-Length beyond the limit is refused before the body comes.
  curl_easy_setopt(curl, CURLOPT_MAXFILESIZE_LARGE, static_cast<curl_off_t>(reply.limit));
  curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, error);
  const CURLcode code = curl_easy_perform(curl);
  long http_status = 0;
  curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &http_status);
  curl_slist_free_all(headers);
  curl_easy_cleanup(curl);

  if (code == CURLE_OPERATION_TIMEDOUT) {
    return absl::DeadlineExceededError(
        absl::StrFormat("no answer from %s within %d ms", url, timeout_ms));
  }
  if (code == CURLE_FILESIZE_EXCEEDED || reply.over_limit) {
    return absl::ResourceExhaustedError(
        absl::StrFormat("the reply to POST %s exceeds max_reply_bytes (%d bytes); transfer aborted",
                        url, reply.limit));
  }
  if (code != CURLE_OK) {
    return absl::UnavailableError(absl::StrFormat(
        "POST %s failed: %s", url, Excerpt(error[0] != '\0' ? error : curl_easy_strerror(code))));
  }
  if (http_status != 200) return HttpErrorStatus(http_status, reply.body, url);
  absl::StatusOr<std::string> answer = ChatCompletionAnswer(reply.body);
  if (!answer.ok()) return AtUrl(answer.status(), url);
  return answer;
}

}  // namespace p2a::proxy
