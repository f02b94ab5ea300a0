#pragma once

#include <chrono>
#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>
#include "api/httplib_include.h"

#include "api/auth.h"
#include "api/problem.h"
#include "core/result.h"

// What every route handler shares: replies, query parameters, ETags, and the wrapper that
// labels a route for metrics and turns a Status into problem+json. Internal to api/.
namespace posedb::api {

// Per-request bookkeeping: a server thread serves one request at a time.
struct RequestScope {
  std::chrono::steady_clock::time_point start;
  std::string route = "unmatched";
  Principal principal;  // set before routing
};
RequestScope& CurrentRequest();

void ReplyJson(httplib::Response& res, int status, const nlohmann::ordered_json& body);
void ReplyProblem(httplib::Response& res, const Problem& problem);
void ReplyStatus(httplib::Response& res, const core::Status& status);
// 503 "overloaded" with Retry-After and Connection: close, for a connection the server took
// when it had no thread free (shed_queue.h).
void ReplyOverloaded(httplib::Response& res);
// Reads a body to its end and drops it, so that a refusal can be read by a client that sends
// the whole body before it reads. The request firewall has bounded it already.
void DrainBody(const httplib::ContentReader& reader);

std::optional<std::string> Param(const httplib::Request& req, const std::string& name);
// An integer query parameter in [lo, hi]; kInvalidArgument naming it otherwise.
core::Result<int> IntParam(const httplib::Request& req, const std::string& name, int fallback,
                           int lo, int hi);

// Sets the strong ETag of `sha256`; true (and a 304) when the client has these bytes.
bool NotModified(const httplib::Request& req, httplib::Response& res, const std::string& sha256);

// The same for a content-addressed URL (/v1/blobs/{sha256}), whose bytes never change: the
// client may keep them for a year without asking again (Cache-Control immutable).
bool NotModifiedImmutable(const httplib::Request& req, httplib::Response& res,
                          const std::string& sha256);

// A handler that returns a Status; errors become problem+json.
using StatusHandler = std::function<core::Status(const httplib::Request&, httplib::Response&)>;
httplib::Server::Handler Wrap(std::string route_label, StatusHandler handler);

}  // namespace posedb::api
