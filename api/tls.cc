#include "api/tls.h"

#include <poll.h>

#include <cerrno>
#include <climits>

#include <openssl/err.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>

namespace posedb::api {
namespace {

// The oldest queued OpenSSL error in words, and the queue emptied.
std::string OpenSslError(std::string_view fallback) {
  const unsigned long code = ERR_get_error();
  ERR_clear_error();
  if (code == 0) return std::string(fallback);
  char text[256];
  ERR_error_string_n(code, text, sizeof text);
  return text;
}

// Waits until `fd` has `events` or `deadline` passes; false on the deadline or an error.
bool WaitFor(int fd, short events, Deadline deadline) {
  for (;;) {
    const auto left =
        std::chrono::ceil<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{fd, events, 0};
    const int n = ::poll(&p, 1, static_cast<int>(std::min<long long>(left.count(), INT_MAX)));
    if (n > 0) return true;
    if (n < 0 && errno != EINTR) return false;
  }
}

// Waits for what OpenSSL asked for after `result`; false when the operation failed for good.
bool WaitForTls(ssl_st* ssl, int result, Deadline deadline) {
  switch (SSL_get_error(ssl, result)) {
    case SSL_ERROR_WANT_READ:
      return WaitFor(SSL_get_fd(ssl), POLLIN, deadline);
    case SSL_ERROR_WANT_WRITE:
      return WaitFor(SSL_get_fd(ssl), POLLOUT, deadline);
    default:
      return false;
  }
}

}  // namespace

TlsSession::~TlsSession() { SSL_free(ssl_); }

long TlsSession::Read(char* out, std::size_t size, Deadline deadline) {
  const int want = static_cast<int>(std::min<std::size_t>(size, INT_MAX));
  for (;;) {
    ERR_clear_error();
    const int n = SSL_read(ssl_, out, want);
    if (n > 0) return n;
    const int error = SSL_get_error(ssl_, n);
    // A clean close_notify, or a peer that closed its socket without one (curl often does).
    if (error == SSL_ERROR_ZERO_RETURN) return 0;
    if (error == SSL_ERROR_SYSCALL && ERR_peek_error() == 0) return 0;
    if (!WaitForTls(ssl_, n, deadline)) return -1;
  }
}

long TlsSession::Write(const char* data, std::size_t size, Deadline deadline) {
  std::size_t done = 0;
  while (done < size) {
    ERR_clear_error();
    // Without partial writes a retry passes the same buffer, as OpenSSL requires.
    const int chunk = static_cast<int>(std::min<std::size_t>(size - done, INT_MAX));
    const int n = SSL_write(ssl_, data + done, chunk);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
    } else if (!WaitForTls(ssl_, n, deadline)) {
      return -1;
    }
  }
  return static_cast<long>(size);
}

bool TlsSession::HasPending() const { return SSL_pending(ssl_) > 0; }

void TlsSession::Shutdown() {
  ERR_clear_error();
  SSL_shutdown(ssl_);
  ERR_clear_error();
}

core::Result<std::shared_ptr<ssl_ctx_st>> TlsContext::MakeContext(const TlsFiles& files) {
  ERR_clear_error();
  std::shared_ptr<SSL_CTX> ctx(SSL_CTX_new(TLS_server_method()), SSL_CTX_free);
  if (!ctx) return core::InternalError("tls", OpenSslError("SSL_CTX_new failed"));
  SSL_CTX_set_min_proto_version(ctx.get(), TLS1_2_VERSION);
  SSL_CTX_set_max_proto_version(ctx.get(), TLS1_3_VERSION);
  SSL_CTX_set_options(
      ctx.get(), SSL_OP_NO_COMPRESSION | SSL_OP_NO_RENEGOTIATION | SSL_OP_CIPHER_SERVER_PREFERENCE);
  // The leaf first, then the intermediates a client needs to reach its trusted root.
  if (SSL_CTX_use_certificate_chain_file(ctx.get(), files.cert_file.c_str()) != 1) {
    return core::InvalidArgumentError(
        "tls_cert",
        files.cert_file + ": not a PEM certificate chain: " + OpenSslError("unreadable"));
  }
  if (SSL_CTX_use_PrivateKey_file(ctx.get(), files.key_file.c_str(), SSL_FILETYPE_PEM) != 1) {
    return core::InvalidArgumentError(
        "tls_key", files.key_file + ": not a PEM private key: " + OpenSslError("unreadable"));
  }
  if (SSL_CTX_check_private_key(ctx.get()) != 1) {
    return core::InvalidArgumentError(
        "tls_cert",
        files.key_file + " is not the key of " + files.cert_file + ": " + OpenSslError("mismatch"));
  }
  if (!files.client_ca_file.empty()) {
    STACK_OF(X509_NAME)* names = SSL_load_client_CA_file(files.client_ca_file.c_str());
    if (names == nullptr ||
        SSL_CTX_load_verify_locations(ctx.get(), files.client_ca_file.c_str(), nullptr) != 1) {
      if (names != nullptr) sk_X509_NAME_pop_free(names, X509_NAME_free);
      return core::InvalidArgumentError(
          "tls_client_ca",
          files.client_ca_file + ": no PEM CA certificate: " + OpenSslError("unreadable"));
    }
    SSL_CTX_set_client_CA_list(ctx.get(), names);  // takes ownership
    SSL_CTX_set_verify(ctx.get(), SSL_VERIFY_PEER | SSL_VERIFY_FAIL_IF_NO_PEER_CERT, nullptr);
  }
  return ctx;
}

core::Result<std::unique_ptr<TlsContext>> TlsContext::Load(TlsFiles files) {
  POSEDB_ASSIGN_OR_RETURN(std::shared_ptr<SSL_CTX> ctx, MakeContext(files));
  std::unique_ptr<TlsContext> out(new TlsContext(std::move(files)));
  core::MutexLock lock(out->mu_);
  out->ctx_ = std::move(ctx);
  return out;
}

TlsContext::~TlsContext() = default;

core::Status TlsContext::Reload() {
  // Built outside the lock; only the pointer swap is under it. Connections that hold an SSL
  // made from the old context keep it alive (SSL_new takes a reference).
  POSEDB_ASSIGN_OR_RETURN(std::shared_ptr<SSL_CTX> ctx, MakeContext(files_));
  core::MutexLock lock(mu_);
  ctx_ = std::move(ctx);
  return core::OkStatus();
}

std::string TlsContext::Subject() const {
  std::shared_ptr<SSL_CTX> ctx;
  {
    core::MutexLock lock(mu_);
    ctx = ctx_;
  }
  X509* cert = SSL_CTX_get0_certificate(ctx.get());
  if (cert == nullptr) return "";
  char text[512];
  X509_NAME_oneline(X509_get_subject_name(cert), text, sizeof text);
  return text;
}

core::Result<std::unique_ptr<TlsSession>> TlsContext::Accept(int fd, Deadline deadline) const {
  std::shared_ptr<SSL_CTX> ctx;
  {
    core::MutexLock lock(mu_);
    ctx = ctx_;
  }
  ERR_clear_error();
  SSL* ssl = SSL_new(ctx.get());
  if (ssl == nullptr) return core::InternalError("tls", OpenSslError("SSL_new failed"));
  auto session = std::make_unique<TlsSession>(ssl);
  if (SSL_set_fd(ssl, fd) != 1) return core::InternalError("tls", OpenSslError("SSL_set_fd"));
  for (;;) {
    ERR_clear_error();
    const int result = SSL_accept(ssl);
    if (result == 1) return session;
    const int error = SSL_get_error(ssl, result);
    if ((error != SSL_ERROR_WANT_READ && error != SSL_ERROR_WANT_WRITE) ||
        !WaitForTls(ssl, result, deadline)) {
      const bool timed_out = error == SSL_ERROR_WANT_READ || error == SSL_ERROR_WANT_WRITE;
      return core::UnavailableError(
          "tls_handshake", timed_out ? "the TLS handshake did not finish in time"
                                     : OpenSslError("the peer closed during the handshake"));
    }
  }
}

}  // namespace posedb::api
