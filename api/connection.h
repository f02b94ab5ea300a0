#pragma once

#include <chrono>
#include <cstddef>
#include <map>
#include <memory>
#include <string>

#include "api/httplib_include.h"
#include "api/shed_queue.h"
#include "api/tls.h"
#include "core/mutex.h"
#include "core/thread_annotations.h"

// How the API server holds a connection (issue 19): TLS when configured, a deadline for each
// request head, a minimum rate for bodies, a cap of connections per client address, and idle
// keep-alive connections closed first when connections wait for a thread. cpp-httplib parses
// and routes requests (Server::process_request); this code owns the socket around them.
// Internal to api/.
namespace posedb::api {

struct ConnectionLimits {
  std::chrono::milliseconds head_timeout{5000};   // first byte of a request to its last header
  std::chrono::milliseconds read_timeout{10000};  // the longest silence within a read
  std::chrono::milliseconds write_timeout{30000};
  std::chrono::milliseconds keep_alive_timeout{5000};  // idle between requests
  std::size_t keep_alive_max_requests = 1000;
  // A body must arrive at min_body_rate bytes per second on average, after a grace period:
  // by t seconds after its head, grace + t * rate bytes (a declared length or chunks alike).
  std::size_t min_body_rate = 16 << 10;
  std::chrono::milliseconds body_grace{10000};
  int max_per_client = 64;  // open connections from one address; 0: no cap
};

// Open connections by client address. Thread-safe.
class ClientCounts {
 public:
  // Counts one more connection from `address`; false (and nothing counted) when `cap`
  // connections from it are open already (cap 0: no cap).
  bool Enter(const std::string& address, int cap) EXCLUDES(mu_);
  void Leave(const std::string& address) EXCLUDES(mu_);

 private:
  core::Mutex mu_;
  std::map<std::string, int> open_ GUARDED_BY(mu_);
};

// cpp-httplib's server with posedb's connection handling: bind it with cpp-httplib's
// bind_to_port or bind_to_any_port, then Serve() and Stop() (not listen_after_bind and stop).
// The accept loop is posedb's, so that a connection over its address's cap is refused on the
// accepting thread and never takes a worker or a place in the wait list.
class HttpServer : public httplib::Server {
 public:
  // `tls` null: plain HTTP. `crowding` is the task queue's signal (shed_queue.h).
  HttpServer(ConnectionLimits limits, std::shared_ptr<const TlsContext> tls,
             std::shared_ptr<Crowding> crowding);

  // cpp-httplib keeps its listening socket protected; the backlog it passes to listen(2) is
  // a compile-time 5 in Debian's build, so posedb calls listen(2) again with its own.
  int listening_socket() const { return svr_sock_; }

  // Accepts connections on the bound socket and serves each on a thread of the task queue
  // (new_task_queue) until Stop(); then waits for the open connections to end. False when
  // nothing is bound.
  bool Serve();
  // Closes the listening socket: Serve() returns once open connections end (idle ones within
  // 100 ms). Thread-safe.
  void Stop();

 private:
  bool process_and_close_socket(socket_t sock) override;

  const ConnectionLimits limits_;
  const std::shared_ptr<const TlsContext> tls_;
  const std::shared_ptr<Crowding> crowding_;
  ClientCounts clients_;
};

// Called when a request's head has been read and screened (the pre-routing and 100-continue
// handlers): from here on the minimum body rate applies to the connection of this thread.
void BodyStarts();

// Called when a response that says "Connection: close" has gone out (the logger): the
// connection of this thread reads no further request, even one already received.
void CloseAfterResponse();

// Called when a request is answered without reading its body (a refusal from its head): before
// the connection closes, what the client still sends is read and dropped for a bounded time,
// so that the client, still writing, reads the answer instead of a reset (connection.cc Linger).
void BodyLeftUnread();

}  // namespace posedb::api
