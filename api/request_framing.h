#pragma once

#include <optional>
#include <string>

#include "api/httplib_include.h"

// Request smuggling defences (RFC 9112 sections 6.1 and 6.3): a request whose framing two
// parsers could read differently is refused before its body is read, so a proxy in front of
// posedb and posedb itself never disagree on where one request ends and the next begins.
namespace posedb::api {

struct FramingRefusal {
  int status;
  const char* reason;
  std::string detail;
};

// The refusal for `req`, or nullopt when its framing is unambiguous: at most one
// Content-Length (1 to 20 digits, no sign), never with Transfer-Encoding, Transfer-Encoding
// only "chunked" (501 for other codings), header names that are tokens and values free of
// CR, LF and NUL (what a folded or injected header line leaves behind). Thread-safe.
std::optional<FramingRefusal> CheckFraming(const httplib::Request& req);

}  // namespace posedb::api
