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

// The HTTP status for a Status: reasons "unauthenticated" 401 and "forbidden" 403 first;
// kInvalidArgument 400 (422 for a mesh that does not parse, 415
// for an unknown format), kNotFound 404, kAlreadyExists 409, kFailedPrecondition 409 (422 for
// a part that cannot be computed), kResourceExhausted 413 (507 for a full disk, 429 for a rate
// limit), kUnavailable 503, kDeadlineExceeded 504 (422 for a parser timeout), kCancelled 499,
// everything else 500.
int HttpStatusFor(const core::Status& status);

// A Problem for a Status: title from the HTTP status, detail from the message.
Problem ProblemFor(const core::Status& status);
Problem MakeProblem(int http_status, std::string_view reason, std::string detail);

std::string ProblemBody(const Problem& problem);
std::string_view ReasonPhrase(int http_status);

}  // namespace posedb::api
