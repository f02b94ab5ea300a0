#pragma once

#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "core/status.h"

// Errors as application/problem+json (RFC 9457) and the one table that maps Status codes to
// HTTP (docs/STYLE.md rule 15). Nothing below api/ knows HTTP.
namespace posedb::api {

inline constexpr std::string_view kProblemJson = "application/problem+json";

struct Problem {
  int status = 500;
  std::string title;
  std::string detail;
  std::string type;  // a stable URN naming the kind of problem: "urn:posedb:problem:<reason>"
  nlohmann::ordered_json extra = nlohmann::ordered_json::object();  // more members
};

// The HTTP status for a Status, from its code alone (core/status.h says what each means):
// kInvalidArgument 400, kUnauthenticated 401, kPermissionDenied 403, kNotFound 404,
// kAlreadyExists, kFailedPrecondition and kAborted 409, kResourceExhausted 413,
// kUnsupportedFormat 415, kInvalidContent and kParserFailed 422, kRateLimited 429,
// kCancelled 499, kInternal and kDataLoss 500, kUnimplemented 501, kUnavailable 503,
// kDeadlineExceeded 504, kDiskFull 507. The reason goes into the problem's type only.
int HttpStatusFor(const core::Status& status);

// A Problem for a Status: title from the HTTP status, detail from the message.
Problem ProblemFor(const core::Status& status);
Problem MakeProblem(int http_status, std::string_view reason, std::string detail);

std::string ProblemBody(const Problem& problem);
std::string_view ReasonPhrase(int http_status);

}  // namespace posedb::api
