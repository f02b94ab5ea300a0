#include "tests/support/test_pki.h"

#include <fstream>
#include <stdexcept>
#include <vector>

#include "tests/support/subprocess.h"

namespace posedb::testing {
namespace {

void Openssl(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {"/usr/bin/openssl"};
  argv.insert(argv.end(), args.begin(), args.end());
  const CommandResult run = RunCommand(argv);
  if (run.exit_code != 0) {
    throw std::runtime_error("openssl " + args[0] + " failed: " + run.err);
  }
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A P-256 key and a certificate request for `subject`.
void KeyAndRequest(const std::string& stem, const std::string& subject) {
  Openssl({"req", "-new", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes",
           "-keyout", stem + ".key", "-out", stem + ".csr", "-subj", subject});
}

void Sign(const std::string& stem, const std::string& issuer, const std::string& extensions) {
  WriteText(stem + ".ext", extensions);
  Openssl({"x509", "-req", "-in", stem + ".csr", "-CA", issuer + ".pem", "-CAkey", issuer + ".key",
           "-CAcreateserial", "-days", "2", "-out", stem + ".pem", "-extfile", stem + ".ext"});
}

void MakeServer(const std::string& dir, const std::string& server_cn) {
  KeyAndRequest(dir + "/leaf", "/CN=" + server_cn);
  Sign(dir + "/leaf", dir + "/intermediate",
       "subjectAltName=IP:127.0.0.1,DNS:localhost\nextendedKeyUsage=serverAuth\n");
  WriteText(dir + "/server-chain.pem",
            ReadText(dir + "/leaf.pem") + ReadText(dir + "/intermediate.pem"));
}

}  // namespace

TestPki MakeTestPki(const std::string& dir, const std::string& server_cn) {
  Openssl({"req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes",
           "-keyout", dir + "/root.key", "-out", dir + "/root.pem", "-days", "2", "-subj",
           "/CN=posedb test root"});
  KeyAndRequest(dir + "/intermediate", "/CN=posedb test intermediate");
  Sign(dir + "/intermediate", dir + "/root",
       "basicConstraints=critical,CA:TRUE,pathlen:0\nkeyUsage=critical,keyCertSign,cRLSign\n");
  MakeServer(dir, server_cn);
  KeyAndRequest(dir + "/client", "/CN=posedb test camera");
  Sign(dir + "/client", dir + "/root", "extendedKeyUsage=clientAuth\n");
  return {dir + "/root.pem", dir + "/server-chain.pem", dir + "/leaf.key", dir + "/client.pem",
          dir + "/client.key"};
}

void RenewServerCertificate(const std::string& dir, const std::string& server_cn) {
  MakeServer(dir, server_cn);
}

}  // namespace posedb::testing
