#include "common/util/arg_parser.h"

#include <cerrno>
#include <cstdio>
#include <cstdlib>

#include "absl/strings/str_format.h"
#include "absl/strings/str_replace.h"

namespace p2a {

ArgParser::ArgParser(std::string usage, std::string summary)
    : usage_(std::move(usage)), summary_(std::move(summary)) {}

void ArgParser::AddPositional(std::string name, std::string help) {
  positionals_.push_back({std::move(name), std::move(help), false, std::nullopt});
}

void ArgParser::AddOption(std::string name, std::string help,
                          std::optional<std::string> default_value, std::string value_name) {
  options_.push_back({std::move(name), std::move(help), false, std::move(default_value), false,
                      std::move(value_name)});
}

void ArgParser::AddFlag(std::string name, std::string help) {
  options_.push_back({std::move(name), std::move(help), true, std::nullopt});
}

void ArgParser::AddRepeatedOption(std::string name, std::string help, std::string value_name) {
  options_.push_back(
      {std::move(name), std::move(help), false, std::nullopt, true, std::move(value_name)});
}

absl::Status ArgParser::Parse(const std::vector<std::string>& args) {
  size_t next_positional = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--help" || arg == "-h") {
      help_requested_ = true;
      return absl::OkStatus();
    }
    if (!arg.starts_with("--")) {
      if (next_positional >= positionals_.size()) {
        return absl::InvalidArgumentError(absl::StrFormat("unexpected argument '%s'", arg));
      }
      values_[positionals_[next_positional++].name] = arg;
      continue;
    }
    std::string name = arg.substr(2), value;
    const size_t eq = name.find('=');
    const bool inline_value = eq != std::string::npos;
    if (inline_value) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    const Spec* spec = nullptr;
    for (const Spec& s : options_) {
      if (s.name == name) spec = &s;
    }
    if (!spec) return absl::InvalidArgumentError(absl::StrFormat("unknown option --%s", name));
    if (spec->is_flag) {
      if (inline_value) {
        return absl::InvalidArgumentError(absl::StrFormat("--%s takes no value", name));
      }
      value = "true";
    } else if (!inline_value) {
      // The next argument whatever it looks like, so that negative numbers and lists of them
      // need no '=' (the Python and Node example clients parse the same way).
      if (i + 1 >= args.size()) {
        return absl::InvalidArgumentError(absl::StrFormat("--%s needs a value", name));
      }
      value = args[++i];
    }
    if (spec->repeated) repeated_values_[name].push_back(value);
    values_[name] = value;
  }
  if (next_positional < positionals_.size()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("missing argument %s", positionals_[next_positional].name));
  }
  return absl::OkStatus();
}

bool ArgParser::ParseOrExit(const std::vector<std::string>& args, int* exit_code) {
  const absl::Status status = Parse(args);
  if (help_requested_) {
    std::printf("%s", Help().c_str());
    *exit_code = 0;
    return false;
  }
  if (!status.ok()) {
    std::fprintf(stderr, "error: %s\n\n%s", std::string(status.message()).c_str(), Help().c_str());
    *exit_code = 2;
    return false;
  }
  return true;
}

int FailWith(const absl::Status& status) {
  std::fprintf(stderr, "error: %s\n", std::string(status.message()).c_str());
  return 1;
}

namespace {

// One line of the help: the name in a column of 22, or on a line of its own where longer.
std::string HelpLine(const std::string& name, const std::string& help) {
  if (name.size() > 22) return absl::StrFormat("  %s\n  %-22s %s\n", name, "", help);
  return absl::StrFormat("  %-22s %s\n", name, help);
}

}  // namespace

std::string ArgParser::Help() const {
  std::string text = absl::StrFormat("usage: %s\n\n%s\n", usage_, summary_);
  if (!positionals_.empty()) text += "\narguments:\n";
  for (const Spec& s : positionals_) text += HelpLine(s.name, s.help);
  text += "\noptions:\n";
  for (const Spec& s : options_) {
    const std::string name = s.is_flag ? "--" + s.name : "--" + s.name + " " + s.value_name;
    std::string help = s.help;
    // Many options state a default they compute in their help text, "(default 16)"; written as
    // the parser writes the declared ones, so that the help has one format. Not in a flag's
    // text, which has no default and where "(default preset)" means something else.
    if (!s.is_flag) help = absl::StrReplaceAll(help, {{"(default ", "(default: "}});
    if (s.repeated) help += " (repeatable)";
    if (s.default_value) help += absl::StrFormat(" (default: %s)", *s.default_value);
    text += HelpLine(name, help);
  }
  text += HelpLine("--help", "print this help");
  return text;
}

const std::string& ArgParser::positional(const std::string& name) const { return values_.at(name); }

std::optional<std::string> ArgParser::option(const std::string& name) const {
  if (auto it = values_.find(name); it != values_.end()) return it->second;
  for (const Spec& s : options_) {
    if (s.name == name) return s.default_value;
  }
  return std::nullopt;
}

bool ArgParser::flag(const std::string& name) const { return values_.count(name) > 0; }

std::vector<std::string> ArgParser::options(const std::string& name) const {
  if (auto it = repeated_values_.find(name); it != repeated_values_.end()) return it->second;
  return {};
}

absl::StatusOr<int> ArgParser::IntOption(const std::string& name) const {
  const std::optional<std::string> text = option(name);
  if (!text) return absl::InvalidArgumentError(absl::StrFormat("--%s is required", name));
  char* end = nullptr;
  errno = 0;
  const long value = std::strtol(text->c_str(), &end, 10);
  if (text->empty() || *end != '\0' || errno == ERANGE) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--%s must be an integer, got '%s'", name, *text));
  }
  return static_cast<int>(value);
}

absl::StatusOr<double> ArgParser::DoubleOption(const std::string& name) const {
  const std::optional<std::string> text = option(name);
  if (!text) return absl::InvalidArgumentError(absl::StrFormat("--%s is required", name));
  char* end = nullptr;
  const double value = std::strtod(text->c_str(), &end);
  if (text->empty() || *end != '\0') {
    return absl::InvalidArgumentError(
        absl::StrFormat("--%s must be a number, got '%s'", name, *text));
  }
  return value;
}

}  // namespace p2a
