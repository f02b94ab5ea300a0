// `posedb serve --tls-cert --tls-key` (issue 19) against curl, cpp-httplib's client and a raw
// OpenSSL client: HTTPS with a chain, plain HTTP refused on the same port, TLS 1.2 and 1.3
// only, SIGHUP reloads the certificate while open connections go on, client certificates,
// and the warning for plain HTTP on a non-loopback address. The certificates are made with the
// openssl tool for each test (tests/support/test_pki.h).
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>

#include <nlohmann/json.hpp>
#include "api/httplib_include.h"

#include "tests/support/server_process.h"
#include "tests/support/subprocess.h"
#include "tests/support/test_paths.h"
#include "tests/support/test_pki.h"

namespace posedb {
namespace {

using nlohmann::json;
using testing::CommandResult;
using testing::RunCommand;
using testing::ServerProcess;

// One TLS connection made with OpenSSL directly, so that a test can keep it open across a
// reload and read the certificate it was served.
class TlsConnection {
 public:
  TlsConnection(int port, const std::string& ca_file) {
    ctx_ = SSL_CTX_new(TLS_client_method());
    SSL_CTX_load_verify_locations(ctx_, ca_file.c_str(), nullptr);
    SSL_CTX_set_verify(ctx_, SSL_VERIFY_PEER, nullptr);
    fd_ = testing::ConnectLoopback(port, 5);
    ssl_ = SSL_new(ctx_);
    SSL_set_fd(ssl_, fd_);
    SSL_set1_host(ssl_, "127.0.0.1");
    connected_ = fd_ >= 0 && SSL_connect(ssl_) == 1;
  }
  ~TlsConnection() {
    SSL_free(ssl_);
    SSL_CTX_free(ctx_);
    if (fd_ >= 0) ::close(fd_);
  }
  TlsConnection(const TlsConnection&) = delete;
  TlsConnection& operator=(const TlsConnection&) = delete;

  bool connected() const { return connected_; }
  std::string PeerSubject() const {
    X509* cert = SSL_get1_peer_certificate(ssl_);
    if (cert == nullptr) return "";
    char text[256];
    X509_NAME_oneline(X509_get_subject_name(cert), text, sizeof text);
    X509_free(cert);
    return text;
  }
  // GET `path` on this connection (kept alive); the response head and body, "" on failure.
  std::string Get(const std::string& path) {
    const std::string request = "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
    if (SSL_write(ssl_, request.data(), static_cast<int>(request.size())) <= 0) return "";
    std::string response;
    char buffer[4096];
    // The server's answers carry a Content-Length; read until the body is complete.
    for (;;) {
      const int n = SSL_read(ssl_, buffer, sizeof buffer);
      if (n <= 0) return response;
      response.append(buffer, static_cast<std::size_t>(n));
      const auto head_end = response.find("\r\n\r\n");
      const auto length_at = response.find("Content-Length: ");
      if (head_end != std::string::npos && length_at != std::string::npos) {
        const std::size_t length = std::stoul(response.substr(length_at + 16));
        if (response.size() >= head_end + 4 + length) return response;
      }
    }
  }

 private:
  SSL_CTX* ctx_ = nullptr;
  SSL* ssl_ = nullptr;
  int fd_ = -1;
  bool connected_ = false;
};

CommandResult Curl(std::vector<std::string> args) {
  args.insert(args.begin(), {"/usr/bin/curl", "--silent", "--show-error", "--max-time", "10"});
  return RunCommand(args);
}

class TlsTest : public ::testing::Test {
 protected:
  void SetUp() override { pki_ = testing::MakeTestPki(dir_.path()); }

  void Start(std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"--tls-cert", pki_.server_cert, "--tls-key", pki_.server_key};
    args.insert(args.end(), extra.begin(), extra.end());
    server_ = std::make_unique<ServerProcess>(dir_.File("posedb.sqlite"), args);
  }
  std::string Url(const std::string& path) const {
    return "https://127.0.0.1:" + std::to_string(server_->port()) + path;
  }
  // Waits up to 5 s for `text` in the server's log.
  bool LogShows(const std::string& text) const {
    for (int i = 0; i < 100; ++i) {
      if (server_->Log().find(text) != std::string::npos) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }

  testing::TempDir dir_;
  testing::TestPki pki_;
  std::unique_ptr<ServerProcess> server_;
};

TEST_F(TlsTest, HealthzAndTheApiAnswerOverHttpsToCurlAndTheClientLibrary) {
  Start();
  const CommandResult health = Curl({"--cacert", pki_.ca, Url("/healthz")});
  ASSERT_EQ(health.exit_code, 0) << health.err;
  const json body = json::parse(health.out);
  EXPECT_EQ(body["status"], "ok");
  EXPECT_EQ(body["tls"], true);
  EXPECT_EQ(body["plaintext_exposed"], false);
  // The chain (leaf, then intermediate) lets a client that trusts only the root verify.
  const CommandResult by_name =
      Curl({"--cacert", pki_.ca, "--write-out", "%{http_code}", "--output", "/dev/null",
            "https://localhost:" + std::to_string(server_->port()) + "/v1/models"});
  EXPECT_EQ(by_name.out, "200") << by_name.err;
  // A client that does not trust the root refuses the server (curl: 60, peer certificate).
  EXPECT_EQ(Curl({Url("/healthz")}).exit_code, 60);

  httplib::SSLClient client("127.0.0.1", server_->port());
  client.set_ca_cert_path(pki_.ca.c_str());
  client.enable_server_certificate_verification(true);
  auto models = client.Get("/v1/models");
  ASSERT_TRUE(models) << httplib::to_string(models.error());
  EXPECT_EQ(models->status, 200);
  EXPECT_EQ(json::parse(models->body)["models"].size(), 0u);
  auto spec = client.Get("/openapi.yaml");
  ASSERT_TRUE(spec);
  EXPECT_NE(spec->body.find("plaintext_exposed"), std::string::npos);
}

TEST_F(TlsTest, PlainHttpOnTheTlsPortGetsA400AndNeverTheApi) {
  Start();
  const int port = server_->port();
  for (const std::string request :
       {"GET /v1/models HTTP/1.1\r\nHost: x\r\n\r\n",
        "POST /v1/keys HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\n\r\n{}",
        "DELETE /v1/models/m_1 HTTP/1.1\r\nHost: x\r\n\r\n"}) {
    const std::string answer = testing::RawExchange(port, request, 5);
    EXPECT_EQ(answer.rfind("HTTP/1.1 400 Bad Request\r\n", 0), 0u) << answer;
    EXPECT_NE(answer.find("urn:posedb:problem:https_required"), std::string::npos) << answer;
    EXPECT_NE(answer.find("Connection: close"), std::string::npos) << answer;
    EXPECT_EQ(answer.find("\"models\""), std::string::npos) << answer;
  }
  const CommandResult curl = Curl({"--write-out", "%{http_code}", "--output", "/dev/null",
                                   "http://127.0.0.1:" + std::to_string(port) + "/healthz"});
  EXPECT_EQ(curl.out, "400") << curl.err;
  // The server lives on and answers HTTPS.
  EXPECT_EQ(Curl({"--cacert", pki_.ca, Url("/healthz")}).exit_code, 0);
  EXPECT_EQ(server_->Log().find("/v1/models"), std::string::npos) << server_->Log();
}

TEST_F(TlsTest, OnlyTls12AndTls13AreSpoken) {
  Start();
  for (const auto& [min, max] : std::vector<std::pair<std::string, std::string>>{
           {"--tlsv1.2", "1.2"}, {"--tlsv1.3", "1.3"}}) {
    const CommandResult run = Curl({"--cacert", pki_.ca, min, "--tls-max", max, "--write-out",
                                    "%{http_code}", "--output", "/dev/null", Url("/healthz")});
    EXPECT_EQ(run.out, "200") << max << ": " << run.err;
  }
  // TLS 1.1 (the client allowed to offer it): the server answers with a protocol_version alert.
  const CommandResult old = RunCommand({"/usr/bin/openssl", "s_client", "-connect",
                                        "127.0.0.1:" + std::to_string(server_->port()), "-tls1_1",
                                        "-cipher", "DEFAULT@SECLEVEL=0", "-ign_eof"});
  EXPECT_NE(old.exit_code, 0);
  EXPECT_NE((old.out + old.err).find("alert protocol version"), std::string::npos)
      << old.out << old.err;
}

TEST_F(TlsTest, SighupReloadsTheCertificateAndOpenConnectionsGoOn) {
  Start();
  TlsConnection before(server_->port(), pki_.ca);
  ASSERT_TRUE(before.connected());
  EXPECT_EQ(before.PeerSubject(), "/CN=posedb test server");
  EXPECT_EQ(before.Get("/healthz").rfind("HTTP/1.1 200", 0), 0u);

  testing::RenewServerCertificate(dir_.path(), "posedb renewed");
  ASSERT_EQ(::kill(server_->pid(), SIGHUP), 0);
  ASSERT_TRUE(LogShows("TLS certificate reloaded: /CN=posedb renewed")) << server_->Log();
  // The connection opened before the reload answers on, with the certificate it had.
  const std::string again = before.Get("/healthz");
  EXPECT_EQ(again.rfind("HTTP/1.1 200", 0), 0u) << again;
  TlsConnection after(server_->port(), pki_.ca);
  ASSERT_TRUE(after.connected());
  EXPECT_EQ(after.PeerSubject(), "/CN=posedb renewed");

  // A broken file on reload keeps the certificate in use.
  testing::WriteFileBytes(pki_.server_cert, "not a certificate\n");
  ASSERT_EQ(::kill(server_->pid(), SIGHUP), 0);
  ASSERT_TRUE(LogShows("TLS certificate not reloaded, the old one stays")) << server_->Log();
  TlsConnection later(server_->port(), pki_.ca);
  ASSERT_TRUE(later.connected());
  EXPECT_EQ(later.PeerSubject(), "/CN=posedb renewed");
  EXPECT_EQ(later.Get("/healthz").rfind("HTTP/1.1 200", 0), 0u);
}

TEST_F(TlsTest, TlsClientCaRequiresAClientCertificate) {
  Start({"--tls-client-ca", pki_.ca});
  const CommandResult without = Curl({"--cacert", pki_.ca, Url("/healthz")});
  EXPECT_NE(without.exit_code, 0) << without.out;
  EXPECT_EQ(without.out, "");
  const CommandResult with = Curl(
      {"--cacert", pki_.ca, "--cert", pki_.client_cert, "--key", pki_.client_key, Url("/healthz")});
  ASSERT_EQ(with.exit_code, 0) << with.err;
  EXPECT_EQ(json::parse(with.out)["tls"], true);

  httplib::SSLClient client("127.0.0.1", server_->port(), pki_.client_cert, pki_.client_key);
  client.set_ca_cert_path(pki_.ca.c_str());
  auto res = client.Get("/healthz");
  ASSERT_TRUE(res) << httplib::to_string(res.error());
  EXPECT_EQ(res->status, 200);
}

TEST_F(TlsTest, UnusableTlsOptionsStopTheStartWithOneLine) {
  const std::string db = dir_.File("posedb.sqlite");
  const auto serve = [&db](std::vector<std::string> args) {
    args.insert(args.begin(), {testing::PosedbBinary(), "serve", "--db", db, "--port", "0"});
    return RunCommand(args);
  };
  const CommandResult missing =
      serve({"--tls-cert", dir_.File("missing.pem"), "--tls-key", pki_.server_key});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_EQ(testing::LineCount(missing.err), 1) << missing.err;
  EXPECT_NE(missing.err.find("missing.pem: not a PEM certificate chain"), std::string::npos)
      << missing.err;
  // The client's key is not the server certificate's.
  const CommandResult mismatch =
      serve({"--tls-cert", pki_.server_cert, "--tls-key", pki_.client_key});
  EXPECT_EQ(mismatch.exit_code, 1);
  EXPECT_NE(mismatch.err.find("key values mismatch"), std::string::npos) << mismatch.err;
  const CommandResult alone = serve({"--tls-cert", pki_.server_cert});
  EXPECT_EQ(alone.exit_code, 2);
  EXPECT_NE(alone.err.find("--tls-cert and --tls-key go together"), std::string::npos) << alone.err;
}

TEST(TransportTest, PlainHttpOnANonLoopbackAddressWarnsOnceAndHealthzSaysSo) {
  testing::TempDir dir;
  {
    ServerProcess exposed(dir.File("a.sqlite"), {"--bind", "0.0.0.0"});
    httplib::Client client("127.0.0.1", exposed.port());
    auto res = client.Get("/healthz");
    ASSERT_TRUE(res);
    const json body = json::parse(res->body);
    EXPECT_EQ(body["tls"], false);
    EXPECT_EQ(body["plaintext_exposed"], true);
    const std::string log = exposed.Log();
    const std::string warning = "plain HTTP on 0.0.0.0, a non-loopback address";
    const auto at = log.find(warning);
    ASSERT_NE(at, std::string::npos) << log;
    EXPECT_EQ(log.find(warning, at + 1), std::string::npos) << log;
    EXPECT_NE(log.rfind("WARN", at), std::string::npos) << log;
  }
  ServerProcess local(dir.File("b.sqlite"));
  auto res = httplib::Client("127.0.0.1", local.port()).Get("/healthz");
  ASSERT_TRUE(res);
  EXPECT_EQ(json::parse(res->body)["plaintext_exposed"], false);
  EXPECT_EQ(local.Log().find("plain HTTP on"), std::string::npos);
}

// Issue 19: the first byte and the handshake share the connection's one head deadline (5 s),
// so a handshake begun 4 s after the connect, then trickled a byte every 200 ms, is closed 5 s
// after the connect; it was given 5 s of its own (closed after 9 s).
TEST_F(TlsTest, AHandshakeBegunLateGetsNoTimeOfItsOwn) {
  Start();
  const int fd = testing::ConnectLoopback(server_->port(), 0.2);
  ASSERT_GE(fd, 0);
  const auto connected = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::seconds(4));
  // A ClientHello record's header announcing 512 bytes, then one byte at a time.
  const char record[] = {0x16, 0x03, 0x01, 0x02, 0x00};
  ASSERT_EQ(::send(fd, record, sizeof record, MSG_NOSIGNAL), 5);
  double closed_after_s = -1;
  while (closed_after_s < 0) {
    const double lived =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - connected).count();
    char buffer[256];
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);  // waits up to 0.2 s
    const char one = 1;
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) ||
        ::send(fd, &one, 1, MSG_NOSIGNAL) < 0 || lived > 15) {
      closed_after_s = lived;
    }
  }
  ::close(fd);
  EXPECT_GT(closed_after_s, 4.5);
  EXPECT_LT(closed_after_s, 6.5);
  // And the server serves on.
  EXPECT_EQ(Curl({"--cacert", pki_.ca, "--output", "/dev/null", Url("/healthz")}).exit_code, 0);
}

}  // namespace
}  // namespace posedb
