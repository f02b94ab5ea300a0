#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

// The real `posedb serve` binary, started for a test on a free port with its own database.
namespace posedb::testing {

class ServerProcess {
 public:
  // Starts `posedb serve --db db_path --port 0 extra_args...` and waits until it listens.
  // Throws std::runtime_error when it does not come up within 20 s.
  explicit ServerProcess(const std::string& db_path,
                         const std::vector<std::string>& extra_args = {});
  // Stops it with SIGTERM (SIGKILL after 30 s) unless it already exited.
  ~ServerProcess();
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  // Sends `signal` and waits for the exit; returns the exit code, or 128 + signal.
  int Stop(int signal);
  // What the server wrote to stderr so far (its log).
  std::string Log() const;

 private:
  pid_t pid_ = -1;
  int port_ = 0;
  std::string log_path_;
  bool exited_ = false;
};

// A TCP connection to 127.0.0.1:port whose reads give up after read_timeout_s; -1 when it
// cannot connect.
int ConnectLoopback(int port, double read_timeout_s);

// Sends `request` as raw bytes on a fresh connection and returns what comes back until the
// server closes it or a read waits read_timeout_s; "" when it cannot connect.
std::string RawExchange(int port, const std::string& request, double read_timeout_s);

}  // namespace posedb::testing
