#include "server/cli_common.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace posedb::server {

int UsageError(std::string_view message) {
  std::fprintf(stderr, "posedb: error: %.*s\n", static_cast<int>(message.size()), message.data());
  return kExitUsage;
}

int Failure(const core::Status& status) {
  std::fprintf(stderr, "posedb: %s\n", status.message().c_str());
  return kExitFailure;
}

core::Result<ParsedArgs> ParsedArgs::Parse(const std::vector<std::string>& args,
                                           const std::vector<OptionSpec>& specs) {
  ParsedArgs parsed;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg.size() < 3 || arg.rfind("--", 0) != 0) {
      parsed.positional_.push_back(arg);
      continue;
    }
    std::string name = arg.substr(2);
    std::optional<std::string> inline_value;
    if (const size_t eq = name.find('='); eq != std::string::npos) {
      inline_value = name.substr(eq + 1);
      name.resize(eq);
    }
    const OptionSpec* spec = nullptr;
    for (const OptionSpec& candidate : specs) {
      if (candidate.name == name) spec = &candidate;
    }
    if (spec == nullptr) return core::InvalidArgumentError("usage", "unknown option --" + name);
    if (!spec->takes_value) {
      if (inline_value) return core::InvalidArgumentError("usage", "--" + name + " takes no value");
      parsed.values_[name] = "";
      continue;
    }
    if (inline_value) {
      parsed.values_[name] = *inline_value;
    } else if (i + 1 < args.size()) {
      parsed.values_[name] = args[++i];
    } else {
      return core::InvalidArgumentError("usage", "--" + name + " needs a value");
    }
  }
  return parsed;
}

bool ParsedArgs::Has(std::string_view name) const { return values_.find(name) != values_.end(); }

std::optional<std::string> ParsedArgs::Get(std::string_view name) const {
  auto it = values_.find(name);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

core::Result<double> ParsedArgs::GetDouble(std::string_view name, double fallback) const {
  const std::optional<std::string> text = Get(name);
  if (!text) return fallback;
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(text->c_str(), &end);
  if (text->empty() || *end != '\0' || errno != 0 || !std::isfinite(value)) {
    return core::InvalidArgumentError(std::string(name),
                                      "--" + std::string(name) + " must be a number, not '" +
                                          *text + "'");
  }
  return value;
}

core::Result<int> ParsedArgs::GetInt(std::string_view name, int fallback) const {
  const std::optional<std::string> text = Get(name);
  if (!text) return fallback;
  char* end = nullptr;
  errno = 0;
  const long value = std::strtol(text->c_str(), &end, 10);
  if (text->empty() || *end != '\0' || errno != 0 || value < -1'000'000'000 ||
      value > 1'000'000'000) {
    return core::InvalidArgumentError(std::string(name),
                                      "--" + std::string(name) + " must be an integer, not '" +
                                          *text + "'");
  }
  return static_cast<int>(value);
}

std::string OptionsHelp(const std::vector<OptionSpec>& specs) {
  std::string text;
  for (const OptionSpec& spec : specs) {
    std::string left = "  --" + spec.name + (spec.takes_value ? " VALUE" : "");
    if (left.size() < 26) left.resize(26, ' ');
    text += left + " " + spec.help + "\n";
  }
  return text;
}

}  // namespace posedb::server
