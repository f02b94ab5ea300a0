#include "tests/support/job_wait.h"

#include <algorithm>
#include <chrono>
#include <thread>

#include "api/httplib_include.h"

namespace posedb::testing {

nlohmann::json WaitForJob(httplib::Client& client, const std::string& job_id,
                          const std::vector<std::string>& until, int seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
  nlohmann::json job;
  while (std::chrono::steady_clock::now() < deadline) {
    auto res = client.Get("/v1/jobs/" + job_id);
    if (res && res->status == 200) {
      job = nlohmann::json::parse(res->body);
      const std::string state = job.value("state", "");
      if (std::find(until.begin(), until.end(), state) != until.end()) return job;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return job;
}

}  // namespace posedb::testing
