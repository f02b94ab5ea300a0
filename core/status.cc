#include "core/status.h"

namespace posedb::core {

std::string_view StatusCodeName(StatusCode code) {
  switch (code) {
    case StatusCode::kOk:
      return "OK";
    case StatusCode::kCancelled:
      return "CANCELLED";
    case StatusCode::kInvalidArgument:
      return "INVALID_ARGUMENT";
    case StatusCode::kDeadlineExceeded:
      return "DEADLINE_EXCEEDED";
    case StatusCode::kNotFound:
      return "NOT_FOUND";
    case StatusCode::kAlreadyExists:
      return "ALREADY_EXISTS";
    case StatusCode::kFailedPrecondition:
      return "FAILED_PRECONDITION";
    case StatusCode::kResourceExhausted:
      return "RESOURCE_EXHAUSTED";
    case StatusCode::kUnimplemented:
      return "UNIMPLEMENTED";
    case StatusCode::kUnavailable:
      return "UNAVAILABLE";
    case StatusCode::kInternal:
      return "INTERNAL";
    case StatusCode::kDataLoss:
      return "DATA_LOSS";
    case StatusCode::kUnauthenticated:
      return "UNAUTHENTICATED";
    case StatusCode::kPermissionDenied:
      return "PERMISSION_DENIED";
    case StatusCode::kAborted:
      return "ABORTED";
    case StatusCode::kInvalidContent:
      return "INVALID_CONTENT";
    case StatusCode::kUnsupportedFormat:
      return "UNSUPPORTED_FORMAT";
    case StatusCode::kParserFailed:
      return "PARSER_FAILED";
    case StatusCode::kRateLimited:
      return "RATE_LIMITED";
    case StatusCode::kDiskFull:
      return "DISK_FULL";
  }
  return "UNKNOWN";
}

std::string Status::ToString() const {
  if (ok()) return "OK";
  std::string text(StatusCodeName(code_));
  if (!reason_.empty()) text += " (" + reason_ + ")";
  if (!message_.empty()) text += ": " + message_;
  return text;
}

Status Status::WithContext(std::string_view context) const {
  if (ok()) return *this;
  return Status(code_, reason_, std::string(context) + ": " + message_);
}

std::ostream& operator<<(std::ostream& os, const Status& status) { return os << status.ToString(); }

#define POSEDB_DEFINE_ERROR_(Name, Code)                                    \
  Status Name(std::string reason, std::string message) {                    \
    return Status(StatusCode::Code, std::move(reason), std::move(message)); \
  }

POSEDB_DEFINE_ERROR_(CancelledError, kCancelled)
POSEDB_DEFINE_ERROR_(InvalidArgumentError, kInvalidArgument)
POSEDB_DEFINE_ERROR_(DeadlineExceededError, kDeadlineExceeded)
POSEDB_DEFINE_ERROR_(NotFoundError, kNotFound)
POSEDB_DEFINE_ERROR_(AlreadyExistsError, kAlreadyExists)
POSEDB_DEFINE_ERROR_(FailedPreconditionError, kFailedPrecondition)
POSEDB_DEFINE_ERROR_(ResourceExhaustedError, kResourceExhausted)
POSEDB_DEFINE_ERROR_(UnimplementedError, kUnimplemented)
POSEDB_DEFINE_ERROR_(UnavailableError, kUnavailable)
POSEDB_DEFINE_ERROR_(InternalError, kInternal)
POSEDB_DEFINE_ERROR_(DataLossError, kDataLoss)
POSEDB_DEFINE_ERROR_(UnauthenticatedError, kUnauthenticated)
POSEDB_DEFINE_ERROR_(PermissionDeniedError, kPermissionDenied)
POSEDB_DEFINE_ERROR_(AbortedError, kAborted)
POSEDB_DEFINE_ERROR_(InvalidContentError, kInvalidContent)
POSEDB_DEFINE_ERROR_(UnsupportedFormatError, kUnsupportedFormat)
POSEDB_DEFINE_ERROR_(ParserFailedError, kParserFailed)
POSEDB_DEFINE_ERROR_(RateLimitedError, kRateLimited)
POSEDB_DEFINE_ERROR_(DiskFullError, kDiskFull)

#undef POSEDB_DEFINE_ERROR_

}  // namespace posedb::core
