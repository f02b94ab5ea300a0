#include "api/resource_json.h"

#include <chrono>
#include <map>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "api/json_text.h"
#include "core/utf8.h"
#include "jobs/worker_pool.h"
#include "storage/sqlite_store.h"
#include "tests/support/test_paths.h"

namespace posedb::api {
namespace {

using nlohmann::ordered_json;

// The view as a client receives it: written as the server writes responses, parsed again.
ordered_json AsSent(const ordered_json& view) {
  const std::string text = JsonText(view);
  EXPECT_TRUE(core::IsValidUtf8(text)) << text;
  return ordered_json::parse(text);
}

// A job that failed with quotes, backslashes, control characters and multibyte characters in
// its message: the API shows the job's and the model's error as an object whose detail is
// that message, byte for byte.
TEST(ResourceJsonTest, AFailedJobShowsItsErrorWhateverCharactersItsMessageHas) {
  testing::TempDir dir;
  auto store = storage::OpenSqliteStore(dir.File("posedb.sqlite"));
  ASSERT_TRUE(store.ok()) << store.status();
  storage::NewModel in;
  in.model.id = storage::NewId("m");
  in.model.name = "bracket";
  in.model.format = "stl";
  in.model.unit = "mm";
  in.model.options_json = "{}";
  in.model.sha256 = "sha";
  in.original = "solid";
  in.job.id = storage::NewId("j");
  in.job.type = storage::JobType::kPoses;
  in.job.model_id = in.model.id;
  in.job.max_attempts = 1;
  ASSERT_TRUE((*store)->CreateModel(in).ok());
  const std::string message =
      "\"quoted\" back\\slash \x01\x1f\n\ttab Gr\xC3\xB6\xC3\x9F"
      "e \xE2\x82\xAC \xF0\x9F\x94\xA9";
  std::map<storage::JobType, jobs::JobHandler> handlers;
  handlers[storage::JobType::kPoses] = [&message](jobs::JobContext&) {
    return core::InvalidArgumentError("unreadable", message);
  };
  jobs::WorkerPoolOptions options;
  options.workers = 1;
  options.instance_id = "test";
  options.idle_poll = std::chrono::milliseconds(5);
  jobs::WorkerPool pool(**store, std::move(handlers), options);
  ASSERT_TRUE(pool.Start().ok());
  storage::JobRecord job;
  for (int i = 0; i < 500; ++i) {
    auto read = (*store)->GetJob(in.job.id);
    ASSERT_TRUE(read.ok()) << read.status();
    job = *read;
    if (job.state == storage::JobState::kFailed) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  pool.Drain(std::chrono::milliseconds(0));
  ASSERT_EQ(job.state, storage::JobState::kFailed);
  auto model = (*store)->GetModel(in.model.id);
  ASSERT_TRUE(model.ok()) << model.status();

  for (const ordered_json& view : {AsSent(JobJson(job)), AsSent(ModelJson(*model))}) {
    const ordered_json& error = view["error"];
    ASSERT_TRUE(error.is_object()) << view.dump();
    EXPECT_EQ(error["title"], "Invalid input");
    EXPECT_EQ(error["detail"], message);
    EXPECT_EQ(error["reason"], "unreadable");
  }
}

// Stored text that does not parse (an error written by hand by an older server, cut inside a
// UTF-8 character) is shown, not replaced by null: the error stays an error object with the
// text as its detail, other fields show the text as a string.
TEST(ResourceJsonTest, StoredJsonThatDoesNotParseIsShownAsText) {
  storage::JobRecord job;
  job.id = "j_1";
  job.state = storage::JobState::kFailed;
  job.error_json = "{\"title\":\"Invalid input\",\"detail\":\"the reader said Gr\xC3\"}";
  job.result_json = "{\"poses\":";
  const ordered_json view = AsSent(JobJson(job));
  ASSERT_TRUE(view["error"].is_object()) << view.dump();
  EXPECT_EQ(view["error"]["reason"], "unparsed_error");
  const std::string detail = view["error"]["detail"];
  EXPECT_NE(detail.find("the reader said Gr"), std::string::npos) << detail;
  EXPECT_EQ(view["result"], "{\"poses\":");

  storage::ModelRecord model;
  model.id = "m_1";
  model.error_json = job.error_json;
  const ordered_json model_view = AsSent(ModelJson(model));
  ASSERT_TRUE(model_view["error"].is_object()) << model_view.dump();
  EXPECT_EQ(model_view["error"]["reason"], "unparsed_error");

  // An error that parses is shown as it is; none is null.
  job.error_json = R"({"title":"Canceled","detail":"canceled on request"})";
  EXPECT_EQ(AsSent(JobJson(job))["error"]["detail"], "canceled on request");
  job.error_json = "";
  EXPECT_TRUE(AsSent(JobJson(job))["error"].is_null());
}

}  // namespace
}  // namespace posedb::api
