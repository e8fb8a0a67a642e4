#include "common/pointing/point_parsing.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"

namespace p2a {
namespace {

using Points = std::vector<Eigen::Vector2d>;

// The start of `text` for error messages: answers can be long.
std::string Quote(std::string_view text) {
  constexpr size_t kMax = 80;
  if (text.size() <= kMax) return absl::StrFormat("\"%s\"", text);
  return absl::StrFormat("\"%s...\"", text.substr(0, kMax));
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

// A finite number that is all of `s` (blanks around it allowed).
bool ParseNumber(std::string_view s, double* value) {
  s = Trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [end, error] = std::from_chars(s.data(), s.data() + s.size(), *value);
  return error == std::errc() && end == s.data() + s.size() && std::isfinite(*value);
}

// value / scale, when value lies in [0, scale].
absl::StatusOr<double> Normalised(std::string_view token, double scale, std::string_view what,
                                  std::string_view text) {
  double value = 0;
  if (!ParseNumber(token, &value)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s \"%s\" is not a number in answer %s", what, token, Quote(text)));
  }
  if (value < 0 || value > scale) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s %g is outside [0, %g] in answer %s", what, value, scale, Quote(text)));
  }
  return value / scale;
}

// An opening tag `<point ...>` or `<points ...>` and its attributes, in order.
struct Tag {
  std::string_view name;
  std::vector<std::pair<std::string_view, std::string_view>> attributes;

  const std::string_view* Find(std::string_view key) const {
    for (const auto& [k, v] : attributes) {
      if (k == key) return &v;
    }
    return nullptr;
  }
};

bool IsNameChar(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
}

// Every `<point` / `<points` opening tag of `text`. A tag cut off before its '>' or with an
// attribute that is not name="value" is an error: the model's output was truncated or garbled.
absl::StatusOr<std::vector<Tag>> PointTags(std::string_view text) {
  std::vector<Tag> tags;
  size_t pos = 0;
  while ((pos = text.find("<point", pos)) != std::string_view::npos) {
    size_t i = pos + 1;
    while (i < text.size() && IsNameChar(text[i])) ++i;
    Tag tag{text.substr(pos + 1, i - pos - 1), {}};
    pos = i;
    if (tag.name != "point" && tag.name != "points") continue;  // e.g. "<pointer"
    while (true) {
      while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
      if (i >= text.size()) {
        return absl::InvalidArgumentError(
            absl::StrFormat("<%s> tag is not closed with '>' in answer %s", tag.name, Quote(text)));
      }
      if (text[i] == '>' || text.substr(i, 2) == "/>") break;
      const size_t name_start = i;
      while (i < text.size() && IsNameChar(text[i])) ++i;
      const std::string_view key = text.substr(name_start, i - name_start);
      if (key.empty() || i + 1 >= text.size() || text[i] != '=' ||
          (text[i + 1] != '"' && text[i + 1] != '\'')) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "<%s> tag has an attribute that is not name=\"value\" at %s in answer %s", tag.name,
            Quote(text.substr(name_start)), Quote(text)));
      }
      const char quote = text[i + 1];
      const size_t value_start = i + 2;
      const size_t value_end = text.find(quote, value_start);
      if (value_end == std::string_view::npos) {
        return absl::InvalidArgumentError(
            absl::StrFormat("<%s> tag's attribute %s has no closing quote in answer %s", tag.name,
                            key, Quote(text)));
      }
      tag.attributes.emplace_back(key, text.substr(value_start, value_end - value_start));
      i = value_end + 1;
    }
    pos = i;
    tags.push_back(std::move(tag));
  }
  return tags;
}

absl::StatusOr<Eigen::Vector2d> NormalisedPoint(std::string_view x, std::string_view y,
                                                double scale, std::string_view x_name,
                                                std::string_view y_name, std::string_view text) {
  absl::StatusOr<double> nx = Normalised(x, scale, x_name, text);
  if (!nx.ok()) return nx.status();
  absl::StatusOr<double> ny = Normalised(y, scale, y_name, text);
  if (!ny.ok()) return ny.status();
  return Eigen::Vector2d(*nx, *ny);
}

// The attribute index of "x12" for axis 'x': 12; 0 for a name that is not axis + digits.
int AxisIndex(std::string_view key, char axis) {
  if (key.size() < 2 || key[0] != axis) return 0;
  int index = 0;
  const auto [end, error] = std::from_chars(key.data() + 1, key.data() + key.size(), index);
  return error == std::errc() && end == key.data() + key.size() ? index : 0;
}

absl::Status AppendMolmoTag(const Tag& tag, std::string_view text, Points* points) {
  if (tag.name == "point") {
    const std::string_view* x = tag.Find("x");
    const std::string_view* y = tag.Find("y");
    if (x == nullptr || y == nullptr) {
      return absl::InvalidArgumentError(
          absl::StrFormat("<point> tag without x and y attributes in answer %s", Quote(text)));
    }
    absl::StatusOr<Eigen::Vector2d> p = NormalisedPoint(*x, *y, 100, "x", "y", text);
    if (!p.ok()) return p.status();
    points->push_back(*p);
    return absl::OkStatus();
  }
  std::map<int, std::pair<const std::string_view*, const std::string_view*>> numbered;
  for (const auto& [key, value] : tag.attributes) {
    if (const int i = AxisIndex(key, 'x'); i > 0) numbered[i].first = &value;
    if (const int i = AxisIndex(key, 'y'); i > 0) numbered[i].second = &value;
  }
  if (numbered.empty()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("<points> tag without x1, y1, ... attributes in answer %s", Quote(text)));
  }
  for (const auto& [i, xy] : numbered) {
    if (xy.first == nullptr || xy.second == nullptr) {
      return absl::InvalidArgumentError(
          absl::StrFormat("<points> tag has %s%d without %s%d in answer %s", xy.first ? "x" : "y",
                          i, xy.first ? "y" : "x", i, Quote(text)));
    }
    absl::StatusOr<Eigen::Vector2d> p = NormalisedPoint(
        *xy.first, *xy.second, 100, absl::StrFormat("x%d", i), absl::StrFormat("y%d", i), text);
    if (!p.ok()) return p.status();
    points->push_back(*p);
  }
  return absl::OkStatus();
}

std::vector<std::string_view> SplitBlanks(std::string_view s) {
  std::vector<std::string_view> tokens;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    const size_t start = i;
    while (i < s.size() && !std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    if (i > start) tokens.push_back(s.substr(start, i - start));
  }
  return tokens;
}

// Molmo2 separates the groups of several images (or video frames) by one of these; the tab is its
// default, ';' that of its newer format.
bool IsCoordsGroupSeparator(char c) { return c == ';' || c == '\t' || c == ':' || c == ','; }

absl::Status AppendMolmo2Coords(std::string_view coords, std::string_view text, Points* points) {
  size_t start = 0;
  while (start <= coords.size()) {
    size_t end = start;
    while (end < coords.size() && !IsCoordsGroupSeparator(coords[end])) ++end;
    const std::string_view group = coords.substr(start, end - start);
    const std::vector<std::string_view> tokens = SplitBlanks(group);
    start = end + 1;
    if (tokens.empty()) continue;
    // tokens[0] is the image index (or a video frame's time); then (index, x, y) triplets.
    if (tokens.size() < 4 || (tokens.size() - 1) % 3 != 0) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "coords group \"%s\" is not an image index followed by (index, x, y) triplets in "
          "answer %s",
          Trim(group), Quote(text)));
    }
    for (size_t t = 1; t + 2 < tokens.size(); t += 3) {
      absl::StatusOr<Eigen::Vector2d> p =
          NormalisedPoint(tokens[t + 1], tokens[t + 2], 1000, "x", "y", text);
      if (!p.ok()) return p.status();
      points->push_back(*p);
    }
  }
  return absl::OkStatus();
}

// The text between the first '[' and the last ']', or an error naming the format.
absl::StatusOr<std::string_view> BracketedList(std::string_view text, std::string_view format) {
  const size_t open = text.find('[');
  const size_t close = text.rfind(']');
  if (open == std::string_view::npos || close == std::string_view::npos || close < open) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s answer has no [...] list: %s", format, Quote(text)));
  }
  return text.substr(open, close - open + 1);
}

constexpr PointFormat kFormats[] = {PointFormat::kMolmo, PointFormat::kMolmo2,
                                    PointFormat::kRoboPoint, PointFormat::kGemini,
                                    PointFormat::kQwen25Vl};

}  // namespace

std::string_view PointFormatName(PointFormat format) {
  switch (format) {
    case PointFormat::kMolmo:
      return "molmo";
    case PointFormat::kMolmo2:
      return "molmo2";
    case PointFormat::kRoboPoint:
      return "robopoint";
    case PointFormat::kGemini:
      return "gemini";
    case PointFormat::kQwen25Vl:
      return "qwen2.5-vl";
  }
  return "";
}

std::vector<std::string> PointFormatNames() {
  std::vector<std::string> names;
  for (PointFormat f : kFormats) names.emplace_back(PointFormatName(f));
  return names;
}

absl::StatusOr<PointFormat> PointFormatFromName(std::string_view name) {
  for (PointFormat f : kFormats) {
    if (name == PointFormatName(f)) return f;
  }
  return absl::InvalidArgumentError(absl::StrFormat("point format must be one of %s, got \"%s\"",
                                                    absl::StrJoin(PointFormatNames(), ", "), name));
}

absl::StatusOr<Points> ParsePoints(std::string_view text, PointFormat format,
                                   ImageSize model_image) {
  switch (format) {
    case PointFormat::kMolmo:
      return ParseMolmoPoints(text);
    case PointFormat::kMolmo2:
      return ParseMolmo2Points(text);
    case PointFormat::kRoboPoint:
      return ParseRoboPointPoints(text);
    case PointFormat::kGemini:
      return ParseGeminiPoints(text);
    case PointFormat::kQwen25Vl:
      return ParseQwen25VlPoints(text, model_image);
  }
  return absl::InvalidArgumentError("unknown point format");
}

absl::StatusOr<Points> ParseMolmoPoints(std::string_view text) {
  absl::StatusOr<std::vector<Tag>> tags = PointTags(text);
  if (!tags.ok()) return tags.status();
  Points points;
  for (const Tag& tag : *tags) {
    if (absl::Status s = AppendMolmoTag(tag, text, &points); !s.ok()) return s;
  }
  return points;
}

absl::StatusOr<Points> ParseMolmo2Points(std::string_view text) {
  absl::StatusOr<std::vector<Tag>> tags = PointTags(text);
  if (!tags.ok()) return tags.status();
  Points points;
  for (const Tag& tag : *tags) {
    const std::string_view* coords = tag.Find("coords");
    if (coords == nullptr) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "<%s> tag without a coords attribute in answer %s", tag.name, Quote(text)));
    }
    const size_t before = points.size();
    if (absl::Status s = AppendMolmo2Coords(*coords, text, &points); !s.ok()) return s;
    if (points.size() == before) {
      return absl::InvalidArgumentError(
          absl::StrFormat("<%s> tag with empty coords in answer %s", tag.name, Quote(text)));
    }
  }
  return points;
}

absl::StatusOr<Points> ParseRoboPointPoints(std::string_view text) {
  absl::StatusOr<std::string_view> list = BracketedList(text, "RoboPoint");
  if (!list.ok()) return list.status();
  // Inside the brackets: tuples "(x, y)" separated by commas, nothing else.
  std::string_view rest = Trim(list->substr(1, list->size() - 2));
  Points points;
  while (!rest.empty()) {
    const size_t close = rest.find(')');
    if (rest.front() != '(' || close == std::string_view::npos) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "RoboPoint list item %s is not an (x, y) tuple in answer %s", Quote(rest), Quote(text)));
    }
    const std::string_view tuple = rest.substr(1, close - 1);
    const size_t comma = tuple.find(',');
    if (comma == std::string_view::npos || tuple.find(',', comma + 1) != std::string_view::npos) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "RoboPoint tuple (%s) does not hold two numbers in answer %s", tuple, Quote(text)));
    }
    absl::StatusOr<Eigen::Vector2d> p =
        NormalisedPoint(tuple.substr(0, comma), tuple.substr(comma + 1), 1, "x", "y", text);
    if (!p.ok()) return p.status();
    points.push_back(*p);
    rest = Trim(rest.substr(close + 1));
    if (!rest.empty()) {
      if (rest.front() != ',') {
        return absl::InvalidArgumentError(
            absl::StrFormat("RoboPoint tuples are not separated by ',' at %s in answer %s",
                            Quote(rest), Quote(text)));
      }
      rest = Trim(rest.substr(1));
    }
  }
  return points;
}

absl::StatusOr<Points> ParseGeminiPoints(std::string_view text) {
  absl::StatusOr<std::string_view> list = BracketedList(text, "Gemini");
  if (!list.ok()) return list.status();
  const nlohmann::json json = nlohmann::json::parse(*list, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded() || !json.is_array()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("Gemini answer is not a JSON array: %s", Quote(text)));
  }
  Points points;
  for (size_t i = 0; i < json.size(); ++i) {
    const nlohmann::json& item = json[i];
    const std::string where = absl::StrFormat("[%d].point", i);
    if (!item.is_object() || !item.contains("point") || !item["point"].is_array() ||
        item["point"].size() != 2 || !item["point"][0].is_number() ||
        !item["point"][1].is_number()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "Gemini answer's %s is not a [y, x] pair of numbers: %s", where, Quote(text)));
    }
    const double y = item["point"][0].get<double>(), x = item["point"][1].get<double>();
    for (const auto& [value, axis] : {std::pair{y, "y"}, std::pair{x, "x"}}) {
      if (!(value >= 0 && value <= 1000)) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "Gemini answer's %s %s %g is outside [0, 1000]: %s", where, axis, value, Quote(text)));
      }
    }
    points.emplace_back(x / 1000, y / 1000);
  }
  return points;
}

absl::StatusOr<Points> ParseQwen25VlPoints(std::string_view text, ImageSize model_image) {
  if (model_image.width <= 0 || model_image.height <= 0) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "Qwen2.5-VL answers are in pixels, but the size of the image the model saw is not known "
        "(%dx%d): %s",
        model_image.width, model_image.height, Quote(text)));
  }
  absl::StatusOr<std::string_view> list = BracketedList(text, "Qwen2.5-VL");
  if (!list.ok()) return list.status();
  const nlohmann::json json = nlohmann::json::parse(*list, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded() || !json.is_array()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("Qwen2.5-VL answer is not a JSON array: %s", Quote(text)));
  }
  Points points;
  for (size_t i = 0; i < json.size(); ++i) {
    const nlohmann::json& item = json[i];
    const std::string where = absl::StrFormat("[%d].point_2d", i);
    if (!item.is_object() || !item.contains("point_2d") || !item["point_2d"].is_array() ||
        item["point_2d"].size() != 2 || !item["point_2d"][0].is_number() ||
        !item["point_2d"][1].is_number()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "Qwen2.5-VL answer's %s is not an [x, y] pair of numbers: %s", where, Quote(text)));
    }
    const double x = item["point_2d"][0].get<double>(), y = item["point_2d"][1].get<double>();
    if (!(x >= 0 && x <= model_image.width)) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "Qwen2.5-VL answer's %s x %g is outside [0, %d], the width of the image the model saw: "
          "%s",
          where, x, model_image.width, Quote(text)));
    }
    if (!(y >= 0 && y <= model_image.height)) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "Qwen2.5-VL answer's %s y %g is outside [0, %d], the height of the image the model "
          "saw: %s",
          where, y, model_image.height, Quote(text)));
    }
    points.emplace_back(x / model_image.width, y / model_image.height);
  }
  return points;
}

ImageSize Qwen25VlInputSize(ImageSize sent) {
  if (sent.width <= 0 || sent.height <= 0) return {};
  // The vision encoder takes 14-pixel patches merged 2 x 2: each side a multiple of 28.
  constexpr double kFactor = 28;
  constexpr double kMinPixels = 4 * 28 * 28;
  constexpr double kMaxPixels = 16384 * 28 * 28;
  const double w = sent.width, h = sent.height;
  // The processor rounds with Python's round(), half to even, as nearbyint does by default.
  double w_bar = std::max(kFactor, std::nearbyint(w / kFactor) * kFactor);
  double h_bar = std::max(kFactor, std::nearbyint(h / kFactor) * kFactor);
  if (w_bar * h_bar > kMaxPixels) {
    const double beta = std::sqrt(w * h / kMaxPixels);
    w_bar = std::max(kFactor, std::floor(w / beta / kFactor) * kFactor);
    h_bar = std::max(kFactor, std::floor(h / beta / kFactor) * kFactor);
  } else if (w_bar * h_bar < kMinPixels) {
    const double beta = std::sqrt(kMinPixels / (w * h));
    w_bar = std::ceil(w * beta / kFactor) * kFactor;
    h_bar = std::ceil(h * beta / kFactor) * kFactor;
  }
  return {static_cast<int>(w_bar), static_cast<int>(h_bar)};
}

}  // namespace p2a
