#pragma once

#include <string>

// Throwaway certificates for the TLS tests, made with the openssl command-line tool at test
// time: a root CA, an intermediate CA, a server certificate for 127.0.0.1 and localhost signed
// by the intermediate, and a client certificate signed by the root.
namespace posedb::testing {

struct TestPki {
  std::string ca;           // the root CA certificate (what clients trust)
  std::string server_cert;  // the server's certificate, then the intermediate (a chain)
  std::string server_key;
  std::string client_cert;  // signed by the root CA
  std::string client_key;
};

// Writes the files into `dir` (which exists). The server certificate's subject is
// "/CN=<server_cn>". Throws std::runtime_error when openssl fails.
TestPki MakeTestPki(const std::string& dir, const std::string& server_cn = "posedb test server");

// A new server certificate and key from the intermediate of the TestPki in `dir`, written over
// its server_cert and server_key (a renewal).
void RenewServerCertificate(const std::string& dir, const std::string& server_cn);

}  // namespace posedb::testing
