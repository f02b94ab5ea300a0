#pragma once

#include <cstddef>
#include <string>

// Unpredictable bytes from the kernel (getrandom(2)), for ids, API keys and request ids: not
// for simulations, whose random numbers come from an explicit seed (docs/STYLE.md rule 17).
namespace posedb::core {

// Fills `out` with `size` bytes from the kernel's CSPRNG (the urandom source). Blocks only
// before the kernel's pool is first initialised, early in boot. Aborts the process, with a
// log line, if the kernel gives no random bytes at all (a kernel without getrandom(2) and no
// readable /dev/urandom): an id or key must never be guessable. Thread-safe.
void RandomBytes(void* out, size_t size);

// `bytes` random bytes as 2 * `bytes` lowercase hexadecimal digits. Thread-safe.
std::string RandomHex(size_t bytes);

}  // namespace posedb::core
