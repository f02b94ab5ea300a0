#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.h"
#include "core/status.h"

// What every posedb subcommand shares: option parsing and one-line errors.
namespace posedb::server {

inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

// Prints "posedb: error: <message>" on stderr; returns kExitUsage.
int UsageError(std::string_view message);
// Prints "posedb: <status message>" (one line) on stderr; returns kExitFailure.
int Failure(const core::Status& status);

struct OptionSpec {
  std::string name;  // without the leading dashes
  bool takes_value = true;
  std::string help;
};

// Parses "--name value", "--name=value" and "--flag"; everything else is positional.
class ParsedArgs {
 public:
  // kInvalidArgument (reason "usage") for an unknown option or a missing value.
  static core::Result<ParsedArgs> Parse(const std::vector<std::string>& args,
                                        const std::vector<OptionSpec>& specs);

  const std::vector<std::string>& positional() const { return positional_; }
  bool Has(std::string_view name) const;
  std::optional<std::string> Get(std::string_view name) const;

  // Typed values; kInvalidArgument naming the option when the text is not a number.
  core::Result<double> GetDouble(std::string_view name, double fallback) const;
  core::Result<int> GetInt(std::string_view name, int fallback) const;

 private:
  std::vector<std::string> positional_;
  std::map<std::string, std::string, std::less<>> values_;
};

// "  --name VALUE  help" lines for a command's --help.
std::string OptionsHelp(const std::vector<OptionSpec>& specs);

}  // namespace posedb::server
