#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace posedb::api {

// Serialises JSON without ever throwing: strings that came from a client (a request path, a
// model name, a file name) may hold invalid UTF-8, and nlohmann's default dump() throws on it,
// which inside an error handler ends the process. Invalid bytes become U+FFFD instead.
template <class Json>
std::string JsonText(const Json& json, int indent = -1) {
  return json.dump(indent, ' ', false, Json::error_handler_t::replace);
}

}  // namespace posedb::api
