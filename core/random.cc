#include "core/random.h"

#include <fcntl.h>
#include <sys/random.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/logging.h"

namespace posedb::core {
namespace {

// /dev/urandom, for a kernel older than getrandom(2) (Linux 3.17). False when it cannot be read.
bool ReadUrandom(std::uint8_t* out, size_t size) {
  const int fd = ::open("/dev/urandom", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  while (size > 0) {
    const ssize_t n = ::read(fd, out, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    out += n;
    size -= static_cast<size_t>(n);
  }
  ::close(fd);
  return size == 0;
}

}  // namespace

void RandomBytes(void* out, size_t size) {
  auto* p = static_cast<std::uint8_t*>(out);
  // getrandom returns at most 32 MiB a call, and may return fewer bytes when interrupted.
  while (size > 0) {
    const ssize_t n = ::getrandom(p, size, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int error = errno;
      if (error == ENOSYS && ReadUrandom(p, size)) return;
      LogLine(LogLevel::kError, "the kernel gives no random bytes (getrandom: errno " +
                                    std::to_string(error) + "); stopping");
      std::abort();
    }
    p += n;
    size -= static_cast<size_t>(n);
  }
}

std::string RandomHex(size_t bytes) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::vector<std::uint8_t> random(bytes);
  RandomBytes(random.data(), random.size());
  std::string hex;
  hex.reserve(2 * bytes);
  for (std::uint8_t byte : random) {
    hex += kHex[byte >> 4];
    hex += kHex[byte & 0xf];
  }
  return hex;
}

}  // namespace posedb::core
