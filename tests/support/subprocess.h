#pragma once

#include <string>
#include <vector>

// Runs programs for the tests that exercise the real posedb binary.
namespace posedb::testing {

struct CommandResult {
  int exit_code = -1;  // the exit status, or 128 + signal when killed by one
  std::string out;
  std::string err;
};

// Runs `argv` (argv[0] is the program path) to completion, capturing stdout and stderr.
CommandResult RunCommand(const std::vector<std::string>& argv);

// The number of lines of a command's output ('\n' characters): a CLI error is exactly one.
int LineCount(const std::string& text);

}  // namespace posedb::testing
