#include "tests/support/server_process.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <thread>

#include "tests/support/test_paths.h"

namespace posedb::testing {

ServerProcess::ServerProcess(const std::string& db_path,
                             const std::vector<std::string>& extra_args) {
  // A client that is still writing when the server refuses a request and closes the socket
  // (413, 431, ...) must see EPIPE, not die of SIGPIPE: the refusal is what the test checks.
  ::signal(SIGPIPE, SIG_IGN);
  log_path_ = db_path + ".log";
  int out[2];
  if (::pipe2(out, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
  // The landing estimate of each uploaded part stops at 1,000 drops and never by the clock:
  // quick (well under a second for the tests' parts) and the same on a loaded machine. The
  // default budget is tested where it matters (tests/physics/landing_estimate_test.cc).
  std::vector<std::string> argv = {
      PosedbBinary(),         "serve", "--db", db_path, "--port", "0", "--estimate-budget-s", "0",
      "--estimate-max-drops", "1000"};
  argv.insert(argv.end(), extra_args.begin(), extra_args.end());
  std::vector<char*> args;
  for (std::string& arg : argv) args.push_back(arg.data());
  args.push_back(nullptr);
  pid_ = ::fork();
  if (pid_ < 0) throw std::runtime_error("fork failed");
  if (pid_ == 0) {
    const int log = ::open(log_path_.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    ::dup2(out[1], STDOUT_FILENO);
    if (log >= 0) ::dup2(log, STDERR_FILENO);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  ::close(out[1]);
  std::string line;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (line.find('\n') == std::string::npos) {
    const int left = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                          deadline - std::chrono::steady_clock::now())
                                          .count());
    pollfd fd{out[0], POLLIN, 0};
    if (left <= 0 || ::poll(&fd, 1, left) <= 0) break;
    char buffer[256];
    const ssize_t n = ::read(out[0], buffer, sizeof buffer);
    if (n <= 0) break;
    line.append(buffer, static_cast<size_t>(n));
  }
  ::close(out[0]);
  const size_t colon = line.rfind(':');
  if (line.rfind("listening on ", 0) != 0 || colon == std::string::npos) {
    Stop(SIGKILL);
    throw std::runtime_error("posedb serve did not start: " + Log());
  }
  port_ = std::stoi(line.substr(colon + 1));
}

ServerProcess::~ServerProcess() {
  if (!exited_) Stop(SIGTERM);
}

int ServerProcess::Stop(int signal) {
  if (exited_) return -1;
  ::kill(pid_, signal);
  int status = 0;
  for (int i = 0; i < 3000; ++i) {
    const pid_t done = ::waitpid(pid_, &status, WNOHANG);
    if (done == pid_) {
      exited_ = true;
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ::kill(pid_, SIGKILL);
  ::waitpid(pid_, &status, 0);
  exited_ = true;
  return 128 + SIGKILL;
}

std::string ServerProcess::Log() const {
  try {
    return ReadFileBytes(log_path_);
  } catch (const std::exception&) {
    return "";
  }
}

int ConnectLoopback(int port, double read_timeout_s) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) {
    ::close(fd);
    return -1;
  }
  const auto micros = static_cast<long>(read_timeout_s * 1e6);
  timeval timeout{micros / 1'000'000, micros % 1'000'000};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  return fd;
}

std::string RawExchange(int port, const std::string& request, double read_timeout_s) {
  const int fd = ConnectLoopback(port, read_timeout_s);
  if (fd < 0) return "";
  ::send(fd, request.data(), request.size(), MSG_NOSIGNAL);
  std::string response;
  char buffer[4096];
  for (ssize_t n; (n = ::recv(fd, buffer, sizeof buffer, 0)) > 0;) response.append(buffer, n);
  ::close(fd);
  return response;
}

}  // namespace posedb::testing
