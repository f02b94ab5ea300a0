// libFuzzer target: raw bytes as an HTTP request to the real API server (in this process, on a
// loopback port, with a scratch database). The server must answer or close every time and
// keep serving; a crash or a hang is a finding. Coverage guidance covers this harness only
// (the server is built without instrumentation), so the seed corpus of real requests matters.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>

#include "api/api_server.h"
#include "storage/sqlite_store.h"

namespace {

struct Fixture {
  std::unique_ptr<posedb::storage::Store> store;
  std::unique_ptr<posedb::api::ApiServer> server;
  std::thread serving;
  int port = 0;
};

Fixture& Server() {
  static Fixture* fixture = [] {
    auto* f = new Fixture;
    char dir[] = "/tmp/posedb-fuzz-XXXXXX";
    if (::mkdtemp(dir) == nullptr) std::abort();
    f->store = std::move(*posedb::storage::OpenSqliteStore(std::string(dir) + "/db.sqlite"));
    posedb::api::ApiOptions options;
    options.port = 0;
    options.threads = 8;
    options.read_timeout_s = 1;
    options.keep_alive_timeout_s = 1;
    options.head_timeout_ms = 1000;  // an incomplete request costs 1 s, not 5
    options.max_upload_bytes = 1 << 20;
    options.sandbox.helper_binary =
        std::getenv("POSEDB_BINARY") ? std::getenv("POSEDB_BINARY") : "";
    f->server =
        std::make_unique<posedb::api::ApiServer>(*f->store, options, posedb::api::ApiHooks{});
    if (!f->server->Bind().ok()) std::abort();
    f->port = f->server->port();
    f->serving = std::thread([f] { f->server->Serve(); });
    return f;
  }();
  return *fixture;
}

// Whether `reply` holds one whole response: its headers and Content-Length bytes of body.
bool Complete(const std::string& reply) {
  const std::size_t end = reply.find("\r\n\r\n");
  if (end == std::string::npos) return false;
  std::size_t length = 0;
  const std::size_t field = reply.find("Content-Length: ");
  if (field != std::string::npos && field < end)
    length = std::strtoull(reply.c_str() + field + 16, nullptr, 10);
  return reply.size() >= end + 4 + length;
}

// Sends the bytes and reads one response. The socket is not half-closed after sending:
// cpp-httplib checks that the peer is still there before it writes and sends nothing to a
// client that shut down its side, so a half-close would hide every answer.
std::string Exchange(int port, const std::uint8_t* data, std::size_t size) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) std::abort();
  ::send(fd, data, size, MSG_NOSIGNAL);
  // The server answers at once, or waits for the rest of an incomplete request until its 1 s
  // read timeout: not waiting for that keeps the fuzzer at tens of inputs a second, and the
  // periodic health check below still notices a server that stopped answering.
  timeval timeout{0, 200'000};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  std::string reply;
  char buffer[8192];
  for (ssize_t n; !Complete(reply) && (n = ::recv(fd, buffer, sizeof buffer, 0)) > 0;) {
    reply.append(buffer, n);
  }
  ::close(fd);
  return reply;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Fixture& server = Server();
  const std::string reply = Exchange(server.port, data, size);
  // Whatever came in, what goes out is HTTP (or nothing, for bytes that are not a request).
  if (!reply.empty() && reply.rfind("HTTP/1.", 0) != 0) __builtin_trap();
  static int count = 0;
  if (++count % 200 == 0) {
    static const char kHealth[] = "GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
    // Connections left incomplete hold threads for up to 1 s and the server sheds what finds
    // none free (503): a few seconds of retries tell that from a server that stopped.
    std::string health;
    for (int attempt = 0; attempt < 30 && health.rfind("HTTP/1.1 200", 0) != 0; ++attempt) {
      if (attempt > 0) std::this_thread::sleep_for(std::chrono::milliseconds(200));
      health =
          Exchange(server.port, reinterpret_cast<const std::uint8_t*>(kHealth), sizeof kHealth - 1);
    }
    if (health.rfind("HTTP/1.1 200", 0) != 0) {  // the server stopped serving
      std::fprintf(stderr, "health check answered: [%s]\n", health.substr(0, 300).c_str());
      __builtin_trap();
    }
  }
  return 0;
}
