#include "api/problem.h"

#include "api/json_text.h"

namespace posedb::api {

int HttpStatusFor(const core::Status& status) {
  // No default: a new code does not compile until it has its status here.
  switch (status.code()) {
    case core::StatusCode::kOk:
      return 200;
    case core::StatusCode::kInvalidArgument:
      return 400;
    case core::StatusCode::kUnauthenticated:
      return 401;
    case core::StatusCode::kPermissionDenied:
      return 403;
    case core::StatusCode::kNotFound:
      return 404;
    case core::StatusCode::kAlreadyExists:
    case core::StatusCode::kFailedPrecondition:
    case core::StatusCode::kAborted:
      return 409;
    case core::StatusCode::kResourceExhausted:
      return 413;
    case core::StatusCode::kUnsupportedFormat:
      return 415;
    case core::StatusCode::kInvalidContent:
    case core::StatusCode::kParserFailed:
      return 422;
    case core::StatusCode::kRateLimited:
      return 429;
    case core::StatusCode::kCancelled:
      return 499;
    case core::StatusCode::kInternal:
    case core::StatusCode::kDataLoss:
      return 500;
    case core::StatusCode::kUnimplemented:
      return 501;
    case core::StatusCode::kUnavailable:
      return 503;
    case core::StatusCode::kDeadlineExceeded:
      return 504;
    case core::StatusCode::kDiskFull:
      return 507;
  }
  return 500;
}

std::string_view ReasonPhrase(int http_status) {
  switch (http_status) {
    case 400:
      return "Bad Request";
    case 401:
      return "Unauthorized";
    case 403:
      return "Forbidden";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 406:
      return "Not Acceptable";
    case 408:
      return "Request Timeout";
    case 409:
      return "Conflict";
    case 411:
      return "Length Required";
    case 413:
      return "Content Too Large";
    case 414:
      return "URI Too Long";
    case 415:
      return "Unsupported Media Type";
    case 416:
      return "Range Not Satisfiable";
    case 422:
      return "Unprocessable Content";
    case 429:
      return "Too Many Requests";
    case 431:
      return "Request Header Fields Too Large";
    case 499:
      return "Client Closed Request";
    case 500:
      return "Internal Server Error";
    case 501:
      return "Not Implemented";
    case 503:
      return "Service Unavailable";
    case 504:
      return "Gateway Timeout";
    case 507:
      return "Insufficient Storage";
    default:
      return "Error";
  }
}

Problem MakeProblem(int http_status, std::string_view reason, std::string detail) {
  Problem problem;
  problem.status = http_status;
  problem.title = std::string(ReasonPhrase(http_status));
  problem.detail = std::move(detail);
  problem.type = "urn:posedb:problem:" + std::string(reason.empty() ? "error" : reason);
  return problem;
}

Problem ProblemFor(const core::Status& status) {
  return MakeProblem(HttpStatusFor(status), status.reason(), status.message());
}

std::string ProblemBody(const Problem& problem) {
  nlohmann::ordered_json body = {
      {"type", problem.type},
      {"title", problem.title},
      {"status", problem.status},
      {"detail", problem.detail},
  };
  for (const auto& [key, value] : problem.extra.items()) body[key] = value;
  return JsonText(body);
}

}  // namespace posedb::api
