#pragma once

#include <cstddef>
#include <string>
#include <string_view>

// UTF-8 helpers for text that is cut to a length or must be valid before it goes into JSON
// (nlohmann's parser rejects invalid UTF-8, and its dump() throws on it).
namespace posedb::core {

// The longest prefix of `text` with at most `max_bytes` bytes that does not end inside a UTF-8
// character: a cut through a multibyte character moves back to its first byte. Bytes that are
// not UTF-8 are left as they are. Thread-safe.
std::string_view Utf8Prefix(std::string_view text, std::size_t max_bytes);

// Whether `text` is well-formed UTF-8 (no overlong forms, surrogates or code points above
// U+10FFFF). Thread-safe.
bool IsValidUtf8(std::string_view text);

}  // namespace posedb::core
