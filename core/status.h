#pragma once

#include <ostream>
#include <string>
#include <string_view>
#include <utility>

// Status: the one error type of posedb (docs/STYLE.md rule 13), after absl::Status and LevelDB.
namespace posedb::core {

// Canonical codes (Abseil's set, minus the ones posedb has no use for). api/ maps them to HTTP.
enum class StatusCode {
  kOk = 0,
  kCancelled,
  kInvalidArgument,
  kDeadlineExceeded,
  kNotFound,
  kAlreadyExists,
  kFailedPrecondition,
  kResourceExhausted,
  kUnimplemented,
  kUnavailable,
  kInternal,
  kDataLoss,
};

std::string_view StatusCodeName(StatusCode code);

// An error code, a short machine-readable reason ("empty_file", "non_finite", ...) that lets
// callers tell errors of one code apart without parsing text, and a message for people.
// Cheap to copy when ok. Thread-compatible.
class Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string reason, std::string message)
      : code_(code), reason_(std::move(reason)), message_(std::move(message)) {}

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& reason() const { return reason_; }
  const std::string& message() const { return message_; }

  // "INVALID_ARGUMENT (empty_file): the file is empty".
  std::string ToString() const;

  // Returns a copy whose message is "context: message".
  Status WithContext(std::string_view context) const;

  friend bool operator==(const Status& a, const Status& b) {
    return a.code_ == b.code_ && a.reason_ == b.reason_ && a.message_ == b.message_;
  }

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string reason_;
  std::string message_;
};

inline Status OkStatus() { return Status(); }

std::ostream& operator<<(std::ostream& os, const Status& status);

// Constructors per code. `reason` is a stable snake_case token; `message` a sentence fragment
// without a trailing period.
Status CancelledError(std::string reason, std::string message);
Status InvalidArgumentError(std::string reason, std::string message);
Status DeadlineExceededError(std::string reason, std::string message);
Status NotFoundError(std::string reason, std::string message);
Status AlreadyExistsError(std::string reason, std::string message);
Status FailedPreconditionError(std::string reason, std::string message);
Status ResourceExhaustedError(std::string reason, std::string message);
Status UnimplementedError(std::string reason, std::string message);
Status UnavailableError(std::string reason, std::string message);
Status InternalError(std::string reason, std::string message);
Status DataLossError(std::string reason, std::string message);

}  // namespace posedb::core

#define POSEDB_STATUS_CONCAT_INNER_(a, b) a##b
#define POSEDB_STATUS_CONCAT_(a, b) POSEDB_STATUS_CONCAT_INNER_(a, b)

// Evaluates `expr` (a Status) and returns it from the enclosing function when it is an error.
#define POSEDB_RETURN_IF_ERROR(expr)                 \
  do {                                               \
    ::posedb::core::Status posedb_status_ = (expr);  \
    if (!posedb_status_.ok()) return posedb_status_; \
  } while (false)
