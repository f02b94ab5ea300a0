#pragma once

#include <atomic>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "api/auth.h"
#include "api/metrics.h"
#include "api/tls.h"
#include "core/result.h"
#include "jobs/mesh_parse_sandbox.h"
#include "storage/change_events.h"
#include "storage/store.h"

// The HTTP API of docs/DESIGN.md section 5 on cpp-httplib: routes, problem+json errors, limits,
// metrics and request logging. The contract is openapi.yaml at the repository root.
namespace posedb::api {

struct ApiOptions {
  std::string bind = "127.0.0.1";
  int port = 8080;                   // 0: any free port (see ApiServer::port)
  int threads = 64;                  // one per open connection; keep-alive connections hold one
  int max_waiting_connections = 16;  // beyond threads + these, connections get 503 at once
  int listen_backlog = 1024;
  std::size_t max_upload_bytes = std::size_t{256} << 20;
  int read_timeout_s = 10;
  int write_timeout_s = 30;
  int keep_alive_timeout_s = 5;
  int keep_alive_max_requests = 1000;
  // Slow clients (issue 19, docs/RELIABILITY.md "Slow clients"): a request's head must come
  // whole within head_timeout_ms of its first byte, a body at min_body_rate bytes/s after
  // body_grace_ms, and one address may hold max_connections_per_client (0: any number).
  int head_timeout_ms = 5000;
  std::size_t min_body_rate = 16 << 10;
  int body_grace_ms = 10000;
  int max_connections_per_client = 64;
  // Non-null: every connection speaks TLS with this context (the server owns its reloads).
  std::shared_ptr<const TlsContext> tls;
  jobs::SandboxOptions sandbox;  // for checking uploads before they are stored
  AuthOptions auth;
};

// Whether `bind` names a loopback address (127.0.0.1, ::1, localhost): only this machine can
// connect.
bool IsLoopbackAddress(std::string_view bind);

// What the server around the API provides.
struct ApiHooks {
  std::function<void()> job_queued;   // wake a worker
  std::function<int()> busy_workers;  // for /healthz and /metrics
  int workers = 0;
};

class ApiServer {
 public:
  ApiServer(storage::Store& store, ApiOptions options, ApiHooks hooks);
  ~ApiServer();
  ApiServer(const ApiServer&) = delete;
  ApiServer& operator=(const ApiServer&) = delete;

  // Binds the listening socket. kUnavailable "bind" when the address is taken.
  core::Status Bind();
  int port() const { return port_; }
  // Serves until Stop(); returns false when listening failed.
  bool Serve();
  // Stops accepting and ends Serve(); open requests finish. Thread-safe, async-signal-unsafe.
  void Stop();

  Metrics& metrics() { return metrics_; }

  // Where this process's changes of cameras and models are published (the routes publish
  // theirs; the server publishes its jobs' models): the match service listens, so a change
  // reaches its caches before the next match. Thread-safe.
  storage::ChangeEvents& changes() { return changes_; }

 private:
  class Impl;
  Metrics metrics_;                // before impl_, whose handlers use it
  storage::ChangeEvents changes_;  // before impl_, whose match service listens
  const ApiOptions options_;
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
};

}  // namespace posedb::api
