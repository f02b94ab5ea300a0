#pragma once

#include <ostream>
#include <string>
#include <string_view>
#include <utility>

// Status: the one error type of posedb (docs/STYLE.md rule 13), after absl::Status and LevelDB.
namespace posedb::core {

// The codes. Every decision a caller takes on an error is a function of its code: api/problem.h
// maps each code to one HTTP status, jobs/worker_pool.h each to retry or not. The reason
// (below) tells errors of one code apart for people and clients and decides nothing.
//
// The first group is Abseil's canonical set (absl/status/status.h), minus kUnknown and
// kOutOfRange, with Abseil's meanings; in short:
//   kInvalidArgument    the request or its parameters are malformed, whatever the state of the
//                       system (a bad option, unit or query value, a body that is not JSON)
//   kFailedPrecondition the system is not in the state the operation needs, and retrying does
//                       not help until that state is changed (a model whose poses are not
//                       computed yet, a job that has finished)
//   kAborted            the operation lost a race and was abandoned (a job attempt whose lease
//                       another attempt holds now, or that a draining server stopped); the
//                       next level up, the job queue, runs it again
//   kUnavailable        transient: the same call may succeed when retried
//   kUnauthenticated    no valid credentials; kPermissionDenied: the caller may not do this
//
// The second group refines one Abseil code each, for the cases where posedb's clients and job
// queue must tell errors of that code apart; a program that speaks Abseil codes maps each to
// the code named.
//   kInvalidContent     (kInvalidArgument) the request is well formed but the content it
//                       carries cannot be used: a mesh that does not parse, has no triangles,
//                       no volume, non-finite coordinates or its centre of mass outside its
//                       hull; an image that does not decode or has the wrong size; a
//                       calibration image without the chessboard. Abseil's guidance puts
//                       such input under kInvalidArgument, not kFailedPrecondition, because it
//                       fails the same way whatever the state of the system.
//   kUnsupportedFormat  (kInvalidArgument) the content or the format named is not one posedb
//                       reads
//   kParserFailed       (kDeadlineExceeded, kResourceExhausted or kInternal) the sandboxed mesh
//                       parser crashed or ran past its time or memory limit on this input
//                       (jobs/mesh_parse_sandbox.h): most likely the input's fault, as
//                       kInvalidContent, but a loaded machine may have had a part, so a job
//                       tries once more
//   kRateLimited        (kResourceExhausted) the caller is over its request rate; retry later
//   kDiskFull           (kResourceExhausted) the server's disk is full: the server's state, not
//                       the request's; retry later
// kResourceExhausted itself stays for inputs over a size limit (an upload, a frame, a mesh of
// too many triangles) and for resources of one computation (threads, memory, GPU memory).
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
  kUnauthenticated,
  kPermissionDenied,
  kAborted,
  // posedb's refinements (above).
  kInvalidContent,
  kUnsupportedFormat,
  kParserFailed,
  kRateLimited,
  kDiskFull,
};

// "INVALID_ARGUMENT", ...; "UNKNOWN" for a value that is no StatusCode.
std::string_view StatusCodeName(StatusCode code);

// An error code, a short machine-readable reason ("empty_file", "non_finite", ...) that tells
// errors of one code apart without parsing text (clients see it; it decides nothing), and a
// message for people.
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
Status UnauthenticatedError(std::string reason, std::string message);
Status PermissionDeniedError(std::string reason, std::string message);
Status AbortedError(std::string reason, std::string message);
Status InvalidContentError(std::string reason, std::string message);
Status UnsupportedFormatError(std::string reason, std::string message);
Status ParserFailedError(std::string reason, std::string message);
Status RateLimitedError(std::string reason, std::string message);
Status DiskFullError(std::string reason, std::string message);

}  // namespace posedb::core

#define POSEDB_STATUS_CONCAT_INNER_(a, b) a##b
#define POSEDB_STATUS_CONCAT_(a, b) POSEDB_STATUS_CONCAT_INNER_(a, b)

// Evaluates `expr` (a Status) and returns it from the enclosing function when it is an error.
#define POSEDB_RETURN_IF_ERROR(expr)                 \
  do {                                               \
    ::posedb::core::Status posedb_status_ = (expr);  \
    if (!posedb_status_.ok()) return posedb_status_; \
  } while (false)
