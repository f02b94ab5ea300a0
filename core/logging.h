#pragma once

#include <sstream>
#include <string>
#include <string_view>

// One-line structured logging to stderr: "2026-12-12T13:58:32.123Z INFO job 12 running".
// Thread-safe: each line is written with one write(2).
namespace posedb::core {

enum class LogLevel { kDebug = 0, kInfo, kWarning, kError };

// Lines below `level` are dropped. Default kInfo; POSEDB_LOG_LEVEL=debug|info|warning|error.
void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();

void LogLine(LogLevel level, std::string_view message);

namespace internal {
// Collects one line with operator<< and emits it when destroyed.
class LogMessage {
 public:
  explicit LogMessage(LogLevel level) : level_(level) {}
  LogMessage(const LogMessage&) = delete;
  LogMessage& operator=(const LogMessage&) = delete;
  ~LogMessage() { LogLine(level_, stream_.str()); }
  template <typename T>
  LogMessage& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }

 private:
  LogLevel level_;
  std::ostringstream stream_;
};
}  // namespace internal

}  // namespace posedb::core

// POSEDB_LOG(Info) << "job " << id << " running"; the stream is not evaluated when the level
// is off. A for statement rather than if/else, so it nests safely in an unbraced if.
#define POSEDB_LOG(severity)                                                       \
  for (bool posedb_log_on_ =                                                       \
           ::posedb::core::LogLevel::k##severity >= ::posedb::core::GetLogLevel(); \
       posedb_log_on_; posedb_log_on_ = false)                                     \
  ::posedb::core::internal::LogMessage(::posedb::core::LogLevel::k##severity)
