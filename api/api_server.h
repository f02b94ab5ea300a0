#pragma once

#include <atomic>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>

#include "api/auth.h"
#include "api/metrics.h"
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
  jobs::SandboxOptions sandbox;  // for checking uploads before they are stored
  AuthOptions auth;
};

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
