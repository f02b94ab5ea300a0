#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "core/mutex.h"
#include "core/result.h"
#include "core/thread_annotations.h"

// TLS for the API server (issue 19): the server's certificate and key, optional client
// certificates, TLS 1.2 and 1.3 only. OpenSSL lives in tls.cc alone (docs/STYLE.md rule 3);
// connection.cc drives a TlsSession over a socket it owns.
struct ssl_st;
struct ssl_ctx_st;

namespace posedb::api {

struct TlsFiles {
  std::string cert_file;       // PEM: the server's certificate, then any intermediates
  std::string key_file;        // PEM: its private key (unencrypted)
  std::string client_ca_file;  // PEM CA certificates; non-empty: clients must present one
};

using Deadline = std::chrono::steady_clock::time_point;

// One TLS connection over a non-blocking socket the caller owns (and closes after this is
// gone). Belongs to the thread that made it.
class TlsSession {
 public:
  explicit TlsSession(ssl_st* ssl) : ssl_(ssl) {}
  ~TlsSession();
  TlsSession(const TlsSession&) = delete;
  TlsSession& operator=(const TlsSession&) = delete;

  // Up to `size` bytes into `out`, waiting until `deadline`: the count, 0 at the peer's
  // close, -1 on an error or when the deadline passed.
  long Read(char* out, std::size_t size, Deadline deadline);
  // All of `data` by `deadline`: `size`, or -1.
  long Write(const char* data, std::size_t size, Deadline deadline);
  // Decrypted bytes waiting to be read.
  bool HasPending() const;
  // Sends close_notify when the connection ended cleanly (no wait for the peer's).
  void Shutdown();

 private:
  ssl_st* ssl_;
};

// The server's TLS configuration: an OpenSSL context made from TlsFiles, replaced whole by
// Reload (new connections get the new one; open connections keep theirs). Thread-safe.
class TlsContext {
 public:
  // Reads and checks the files. kInvalidArgument "tls_cert" (unreadable, not PEM, or the key
  // does not match the certificate), "tls_key", "tls_client_ca".
  static core::Result<std::unique_ptr<TlsContext>> Load(TlsFiles files);
  ~TlsContext();
  TlsContext(const TlsContext&) = delete;
  TlsContext& operator=(const TlsContext&) = delete;

  // Reads the files again; on an error (the reasons of Load) the old context stays in use.
  core::Status Reload() EXCLUDES(mu_);
  // The subject of the certificate in use, for log lines.
  std::string Subject() const EXCLUDES(mu_);

  // The handshake on non-blocking socket `fd`, done by `deadline`. kUnavailable
  // "tls_handshake" (with OpenSSL's reason) when it fails or times out.
  core::Result<std::unique_ptr<TlsSession>> Accept(int fd, Deadline deadline) const EXCLUDES(mu_);

 private:
  explicit TlsContext(TlsFiles files) : files_(std::move(files)) {}
  static core::Result<std::shared_ptr<ssl_ctx_st>> MakeContext(const TlsFiles& files);

  const TlsFiles files_;
  mutable core::Mutex mu_;
  std::shared_ptr<ssl_ctx_st> ctx_ GUARDED_BY(mu_);
};

}  // namespace posedb::api
