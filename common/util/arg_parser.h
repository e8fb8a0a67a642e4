// A small command-line parser for the project's tools: positional arguments and --name value /
// --name=value / --flag options, each documented, with errors that name the option and value.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace p2a {

class ArgParser {
 public:
  ArgParser(std::string usage, std::string summary);

  // Declare before Parse(). A flag takes no value; an option takes one (with a default or none).
  // value_name is what the help calls the value (--voxel-size METRES); V where not named.
  void AddPositional(std::string name, std::string help);
  void AddOption(std::string name, std::string help, std::optional<std::string> default_value,
                 std::string value_name = "V");
  void AddFlag(std::string name, std::string help);
  // An option that may be given several times (--prompt A --prompt B); read with options().
  void AddRepeatedOption(std::string name, std::string help, std::string value_name = "V");

  // Parses args (without the program and command names). --help anywhere sets help_requested().
  // An option that takes a value takes the next argument as it is, even one that starts with '-'
  // (--workspace -0.3,-0.3,0.2,0.3,0.3,0.8, --offset -1); --name=value works as well.
  absl::Status Parse(const std::vector<std::string>& args);
  // Parse() for a command's main: on --help prints the help and sets *exit_code to 0, on bad
  // arguments prints the error and the help and sets it to 2. Returns whether to go on.
  bool ParseOrExit(const std::vector<std::string>& args, int* exit_code);
  bool help_requested() const { return help_requested_; }
  std::string Help() const;

  const std::string& positional(const std::string& name) const;
  std::optional<std::string> option(const std::string& name) const;
  bool flag(const std::string& name) const;
  // Every value of a repeated option, in the order given (empty when it was not given).
  std::vector<std::string> options(const std::string& name) const;
  absl::StatusOr<int> IntOption(const std::string& name) const;
  absl::StatusOr<double> DoubleOption(const std::string& name) const;

 private:
  struct Spec {
    std::string name, help;
    bool is_flag = false;
    std::optional<std::string> default_value;
    bool repeated = false;
    std::string value_name = "V";
  };
  std::string usage_, summary_;
  std::vector<Spec> positionals_, options_;
  std::map<std::string, std::string> values_;
  std::map<std::string, std::vector<std::string>> repeated_values_;
  bool help_requested_ = false;
};

// Prints "error: MESSAGE" to stderr and returns 1, the exit code of a command that failed.
int FailWith(const absl::Status& status);

}  // namespace p2a
