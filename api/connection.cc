#include "api/connection.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstring>
#include <thread>

#include "api/problem.h"

namespace posedb::api {
namespace {

using Clock = std::chrono::steady_clock;

// Waits until `fd` has `events` or `deadline` passes; false on the deadline or an error.
bool WaitFor(int fd, short events, Deadline deadline) {
  for (;;) {
    const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) return false;
    pollfd p{fd, events, 0};
    const int n = ::poll(&p, 1, static_cast<int>(std::min<long long>(left.count(), INT_MAX)));
    if (n > 0) return true;
    if (n < 0 && errno != EINTR) return false;
  }
}

std::string AddressOf(const sockaddr_storage& address) {
  char text[INET6_ADDRSTRLEN] = "";
  if (address.ss_family == AF_INET) {
    ::inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in&>(address).sin_addr, text,
                sizeof text);
  } else if (address.ss_family == AF_INET6) {
    const auto& v6 = reinterpret_cast<const sockaddr_in6&>(address);
    // An IPv4 client on a dual-stack socket counts as its IPv4 address.
    if (IN6_IS_ADDR_V4MAPPED(&v6.sin6_addr)) {
      ::inet_ntop(AF_INET, &v6.sin6_addr.s6_addr[12], text, sizeof text);
    } else {
      ::inet_ntop(AF_INET6, &v6.sin6_addr, text, sizeof text);
    }
  }
  return text;
}

int PortOf(const sockaddr_storage& address) {
  if (address.ss_family == AF_INET)
    return ntohs(reinterpret_cast<const sockaddr_in&>(address).sin_port);
  if (address.ss_family == AF_INET6)
    return ntohs(reinterpret_cast<const sockaddr_in6&>(address).sin6_port);
  return 0;
}

// Sends all of `data` on non-blocking `fd` by `deadline`; false when it could not.
bool SendAll(int fd, const char* data, std::size_t size, Deadline deadline) {
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::send(fd, data + done, size - done, MSG_NOSIGNAL);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      if (!WaitFor(fd, POLLOUT, deadline)) return false;
    } else {
      return false;
    }
  }
  return true;
}

// Answers a connection in plain HTTP without reading its request, then reads (and drops) what
// it sent for a moment: closing a socket with unread bytes resets it, and a reset can destroy
// the answer before the client reads it.
void RefuseRaw(int fd, int status, std::string_view reason, std::string detail,
               const std::string& extra_headers, std::chrono::milliseconds drain_for) {
  const std::string body = ProblemBody(MakeProblem(status, reason, std::move(detail)));
  const std::string head = "HTTP/1.1 " + std::to_string(status) + " " +
                           std::string(ReasonPhrase(status)) +
                           "\r\nContent-Type: " + std::string(kProblemJson) +
                           "\r\nContent-Length: " + std::to_string(body.size()) + "\r\n" +
                           extra_headers + "Connection: close\r\n\r\n";
  const Deadline deadline = Clock::now() + std::chrono::milliseconds(500);
  if (!SendAll(fd, head.data(), head.size(), deadline) ||
      !SendAll(fd, body.data(), body.size(), deadline)) {
    return;
  }
  ::shutdown(fd, SHUT_WR);
  // What has come, and what follows within 10 ms, at most `drain_for` in all: a refused
  // client that goes on sending slowly must not hold the thread.
  char sink[4096];
  std::size_t drained = 0;
  while (drained < (std::size_t{64} << 10)) {
    const ssize_t n = ::recv(fd, sink, sizeof sink, MSG_DONTWAIT);
    if (n <= 0) break;
    drained += static_cast<std::size_t>(n);
  }
  const Deadline until = Clock::now() + drain_for;
  while (drained < (std::size_t{64} << 10) && Clock::now() < until &&
         WaitFor(fd, POLLIN, std::min(until, Clock::now() + std::chrono::milliseconds(10)))) {
    const ssize_t n = ::recv(fd, sink, sizeof sink, 0);
    if (n <= 0) break;
    drained += static_cast<std::size_t>(n);
  }
}

// Reads and drops what a refused client goes on sending (the body of a request answered from
// its head) until it closes, pauses for kLingerSilence, or kLingerTime or kLingerBytes have
// passed; plain connections are half-closed first, so that the answer is followed by the end.
// Closing a socket with unread bytes resets the connection, and a client still writing its
// body then fails with EPIPE or ECONNRESET, the answer lost in its buffers (nginx calls this a
// lingering close). Bounded, so that a refused client cannot hold the thread.
constexpr std::chrono::milliseconds kLingerTime{2000};
constexpr std::chrono::milliseconds kLingerSilence{1000};
constexpr std::size_t kLingerBytes = std::size_t{32} << 20;

void Linger(int fd, TlsSession* tls) {
  if (tls == nullptr) ::shutdown(fd, SHUT_WR);
  const Deadline until = Clock::now() + kLingerTime;
  static thread_local char sink[64 << 10];
  std::size_t drained = 0;
  while (drained < kLingerBytes) {
    const Deadline deadline = std::min(until, Clock::now() + kLingerSilence);
    long n = -1;
    if (tls != nullptr) {
      n = tls->Read(sink, sizeof sink, deadline);
    } else if (WaitFor(fd, POLLIN, deadline)) {
      n = ::recv(fd, sink, sizeof sink, MSG_DONTWAIT);
      if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
    }
    if (n <= 0) return;
    drained += static_cast<std::size_t>(n);
  }
}

// One connection's byte stream for cpp-httplib: plain or TLS, with the request's deadlines.
class ConnectionStream final : public httplib::Stream {
 public:
  ConnectionStream(int fd, TlsSession* tls, const ConnectionLimits& limits)
      : fd_(fd), tls_(tls), limits_(limits) {}

  // A new request begins: its head must be complete by the head deadline.
  void StartRequest() {
    head_deadline_ = Clock::now() + limits_.head_timeout;
    body_ = false;
  }
  void Close() { close_ = true; }
  bool closing() const { return close_; }
  void LeaveBodyUnread() { body_unread_ = true; }
  bool body_unread() const { return body_unread_; }
  void StartBody() {
    body_ = true;
    body_start_ = Clock::now();
    body_bytes_ = 0;
  }
  bool Buffered() const { return pos_ < end_ || (tls_ != nullptr && tls_->HasPending()); }

  bool is_readable() const override { return Buffered() || WaitFor(fd_, POLLIN, ReadDeadline()); }
  bool is_writable() const override {
    return WaitFor(fd_, POLLOUT, Clock::now() + limits_.write_timeout);
  }

  ssize_t read(char* ptr, size_t size) override {
    if (size == 0) return 0;
    if (pos_ == end_) {
      // Large reads (bodies) go straight to the caller; small ones (the head, byte by byte)
      // through the buffer.
      if (size >= sizeof buffer_) return Count(Fill(ptr, size));
      const long n = Fill(buffer_, sizeof buffer_);
      if (n <= 0) return n;
      pos_ = 0;
      end_ = static_cast<std::size_t>(n);
    }
    const std::size_t n = std::min(size, end_ - pos_);
    std::memcpy(ptr, buffer_ + pos_, n);
    pos_ += n;
    return Count(static_cast<long>(n));
  }

  ssize_t write(const char* ptr, size_t size) override {
    const Deadline deadline = Clock::now() + limits_.write_timeout;
    if (tls_ != nullptr) return tls_->Write(ptr, size, deadline);
    return SendAll(fd_, ptr, size, deadline) ? static_cast<ssize_t>(size) : -1;
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage address{};
    socklen_t length = sizeof address;
    if (::getpeername(fd_, reinterpret_cast<sockaddr*>(&address), &length) == 0) {
      ip = AddressOf(address);
      port = PortOf(address);
    }
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage address{};
    socklen_t length = sizeof address;
    if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length) == 0) {
      ip = AddressOf(address);
      port = PortOf(address);
    }
  }
  socket_t socket() const override { return fd_; }

 private:
  // When the next byte must have come: within the read timeout, before the head deadline
  // while the head is read, and at the minimum rate while a body is.
  Deadline ReadDeadline() const {
    const Deadline silence = Clock::now() + limits_.read_timeout;
    if (!body_) return std::min(silence, head_deadline_);
    if (limits_.min_body_rate == 0) return silence;
    const auto earned = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
        static_cast<double>(body_bytes_) / static_cast<double>(limits_.min_body_rate)));
    return std::min(silence, body_start_ + limits_.body_grace + earned);
  }

  long Count(long n) {
    if (n > 0 && body_) body_bytes_ += static_cast<std::size_t>(n);
    return n;
  }

  // Reads what is there (at least a byte) by the read deadline: the count, 0 at the end, -1
  // on an error or the deadline.
  long Fill(char* out, std::size_t size) {
    const Deadline deadline = ReadDeadline();
    if (tls_ != nullptr) return tls_->Read(out, size, deadline);
    for (;;) {
      const ssize_t n = ::recv(fd_, out, size, 0);
      if (n >= 0) return n;
      if (errno == EINTR) continue;
      if ((errno != EAGAIN && errno != EWOULDBLOCK) || !WaitFor(fd_, POLLIN, deadline)) return -1;
    }
  }

  const int fd_;
  TlsSession* const tls_;
  const ConnectionLimits& limits_;
  char buffer_[4096];
  std::size_t pos_ = 0;
  std::size_t end_ = 0;
  Deadline head_deadline_ = Clock::now();
  bool body_ = false;
  Deadline body_start_;
  std::size_t body_bytes_ = 0;
  bool close_ = false;
  bool body_unread_ = false;
};

thread_local ConnectionStream* t_stream = nullptr;

constexpr std::chrono::milliseconds kStopCheck{100};

}  // namespace

bool ClientCounts::Enter(const std::string& address, int cap) {
  core::MutexLock lock(mu_);
  int& open = open_[address];
  if (cap > 0 && open >= cap) {
    if (open == 0) open_.erase(address);
    return false;
  }
  ++open;
  return true;
}

void ClientCounts::Leave(const std::string& address) {
  core::MutexLock lock(mu_);
  const auto it = open_.find(address);
  if (it != open_.end() && --it->second <= 0) open_.erase(it);
}

HttpServer::HttpServer(ConnectionLimits limits, std::shared_ptr<const TlsContext> tls,
                       std::shared_ptr<Crowding> crowding)
    : limits_(limits), tls_(std::move(tls)), crowding_(std::move(crowding)) {}

bool HttpServer::Serve() {
  if (svr_sock_ == INVALID_SOCKET) return false;
  const std::unique_ptr<httplib::TaskQueue> queue(new_task_queue());
  for (;;) {
    const int listener = svr_sock_;
    if (listener == INVALID_SOCKET) break;
    pollfd p{listener, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(kStopCheck.count())) <= 0) continue;
    sockaddr_storage peer{};
    socklen_t peer_length = sizeof peer;
    const int sock = ::accept4(listener, reinterpret_cast<sockaddr*>(&peer), &peer_length,
                               SOCK_CLOEXEC | SOCK_NONBLOCK);
    if (sock < 0) {
      // Out of file descriptors: give the open connections a moment to end.
      if (errno == EMFILE || errno == ENFILE) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
      continue;
    }
    const int one = 1;
    ::setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    std::string address = AddressOf(peer);
    if (!clients_.Enter(address, limits_.max_per_client)) {
      // Over the cap: refused here, at once, before a thread, a TLS handshake or a read
      // costs anything (with TLS, a close: a plain answer would not be understood).
      if (!tls_) {
        RefuseRaw(sock, 429, "too_many_connections",
                  "too many open connections from this address (at most " +
                      std::to_string(limits_.max_per_client) + ")",
                  "Retry-After: 1\r\n", std::chrono::milliseconds(0));
      }
      ::close(sock);
      continue;
    }
    queue->enqueue([this, sock, address = std::move(address)] {
      process_and_close_socket(sock);
      clients_.Leave(address);
    });
  }
  queue->shutdown();
  return true;
}

void HttpServer::Stop() {
  const int listener = svr_sock_.exchange(INVALID_SOCKET);
  if (listener == INVALID_SOCKET) return;
  ::shutdown(listener, SHUT_RDWR);
  ::close(listener);
}

void BodyStarts() {
  if (t_stream != nullptr) t_stream->StartBody();
}

void CloseAfterResponse() {
  if (t_stream != nullptr) t_stream->Close();
}

void BodyLeftUnread() {
  if (t_stream != nullptr) t_stream->LeaveBodyUnread();
}

bool HttpServer::process_and_close_socket(socket_t sock) {
  ::fcntl(sock, F_SETFL, ::fcntl(sock, F_GETFL) | O_NONBLOCK);
  bool ret = false;
  std::unique_ptr<TlsSession> session;
  // Waits for the connection's next bytes until `until`, checking for a stop every
  // kStopCheck; false when none came, the server stops, or (`idle`) connections wait for
  // threads and this one is idle: it makes way for them.
  const auto await = [&](Deadline until, bool idle) {
    for (;;) {
      if (svr_sock_ == INVALID_SOCKET) return false;
      const Deadline now = Clock::now();
      if (now >= until) return false;
      pollfd fds[2] = {{sock, POLLIN, 0}, {crowding_ ? crowding_->fd() : -1, POLLIN, 0}};
      const auto slice = std::chrono::ceil<std::chrono::milliseconds>(
          std::min(until - now, Clock::duration(kStopCheck)));
      const int n = ::poll(fds, idle ? 2 : 1, static_cast<int>(slice.count()));
      if (n < 0 && errno != EINTR) return false;
      if (fds[0].revents != 0) return true;
      if (idle && fds[1].revents != 0) return false;
    }
  };
  // With TLS the first byte and the whole handshake share one head deadline from the accept:
  // a handshake begun late gets no time of its own, so a connection holds its thread for at
  // most that deadline before its first request begins (which then has its own).
  const Deadline handshake_deadline = Clock::now() + limits_.head_timeout;
  if (tls_ && await(handshake_deadline, /*idle=*/false)) {
    // A TLS connection starts with a handshake record (0x16); anything else is most likely
    // plain HTTP sent to the HTTPS port, which hears so in plain HTTP and never reaches the API.
    unsigned char first = 0;
    const ssize_t peeked = ::recv(sock, &first, 1, MSG_PEEK);
    if (peeked == 1 && first == 0x16) {
      auto accepted = tls_->Accept(sock, handshake_deadline);
      if (accepted.ok()) session = std::move(*accepted);
    } else if (peeked == 1) {
      RefuseRaw(sock, 400, "https_required",
                "this port speaks HTTPS only: send the request to https:// on the same port", "",
                std::chrono::milliseconds(100));
    }
  }
  if (!tls_ || session) {
    ConnectionStream stream(sock, session.get(), limits_);
    t_stream = &stream;
    std::size_t count = limits_.keep_alive_max_requests;
    bool linger = false;
    bool first = true;
    while (count > 0 && svr_sock_ != INVALID_SOCKET) {
      // A new connection's first request has the head deadline to begin; a kept-alive one
      // waits for the next for the keep-alive timeout, or less when others need its thread.
      if (!stream.Buffered() &&
          !await(Clock::now() + (first ? limits_.head_timeout : limits_.keep_alive_timeout),
                 /*idle=*/!first)) {
        break;
      }
      first = false;
      stream.StartRequest();
      bool connection_closed = false;
      ret = process_request(stream, count == 1, connection_closed, nullptr);
      // A refusal that closes (a request smuggled behind it must not be read) ends here too.
      if (!ret || connection_closed || stream.closing()) {
        linger = ret && stream.body_unread();
        break;
      }
      --count;
    }
    t_stream = nullptr;
    if (linger) Linger(sock, session.get());
  }
  if (session && ret) session->Shutdown();
  session.reset();
  ::shutdown(sock, SHUT_RDWR);
  ::close(sock);
  return ret;
}

}  // namespace posedb::api
