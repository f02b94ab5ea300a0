#include "api/request_framing.h"

#include <algorithm>
#include <string_view>

namespace posedb::api {
namespace {

// RFC 9110 section 5.6.2: tchar.
bool IsTokenChar(char c) {
  if ((c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z')) return true;
  return std::string_view("!#$%&'*+-.^_`|~").find(c) != std::string_view::npos;
}

bool IsToken(std::string_view text) {
  return !text.empty() && std::all_of(text.begin(), text.end(), IsTokenChar);
}

bool HasLineBreakOrNul(std::string_view text) {
  return text.find_first_of(std::string_view("\r\n\0", 3)) != std::string_view::npos;
}

bool IsDecimal(std::string_view text) {
  return !text.empty() && text.size() <= 20 &&
         std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
}

std::optional<FramingRefusal> CheckHeaderSyntax(const httplib::Request& req) {
  for (const auto& [name, value] : req.headers) {
    if (!IsToken(name) || HasLineBreakOrNul(value)) {
      return FramingRefusal{400, "bad_header",
                            "a header line is malformed (folded, or with a bare CR or NUL)"};
    }
  }
  return std::nullopt;
}

std::optional<FramingRefusal> CheckLength(const httplib::Request& req) {
  const std::size_t lengths = req.get_header_value_count("Content-Length");
  const std::size_t codings = req.get_header_value_count("Transfer-Encoding");
  if (lengths > 0 && codings > 0) {
    return FramingRefusal{400, "ambiguous_length",
                          "Content-Length and Transfer-Encoding together frame a body twice"};
  }
  if (lengths > 1) {
    return FramingRefusal{400, "ambiguous_length", "more than one Content-Length"};
  }
  if (lengths == 1 && !IsDecimal(req.get_header_value("Content-Length"))) {
    return FramingRefusal{400, "bad_length", "Content-Length is not a non-negative number"};
  }
  if (codings > 1 || (codings == 1 && req.get_header_value("Transfer-Encoding") != "chunked")) {
    return FramingRefusal{501, "transfer_encoding",
                          "the only transfer coding accepted is a single \"chunked\""};
  }
  return std::nullopt;
}

}  // namespace

std::optional<FramingRefusal> CheckFraming(const httplib::Request& req) {
  if (auto refusal = CheckHeaderSyntax(req)) return refusal;
  return CheckLength(req);
}

}  // namespace posedb::api
