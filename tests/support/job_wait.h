#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace httplib {
class Client;
}

// Polling a job of a real server (tests/support/server_process.h) until it reaches a state.
namespace posedb::testing {

// GET /v1/jobs/{job_id} every 50 ms until its state is one of `until` (the final states by
// default) or `seconds` pass; returns the last job read (null when none could be read).
nlohmann::json WaitForJob(httplib::Client& client, const std::string& job_id,
                          const std::vector<std::string>& until = {"succeeded", "failed",
                                                                   "canceled"},
                          int seconds = 120);

}  // namespace posedb::testing
