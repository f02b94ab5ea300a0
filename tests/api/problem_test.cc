#include "api/problem.h"

#include <map>
#include <string>

#include <gtest/gtest.h>

#include "jobs/worker_pool.h"

namespace posedb::api {
namespace {

using core::StatusCode;

// What each code means to a client and to the job queue: the HTTP status it is answered
// with, and whether a job attempt that failed with it is tried again, as the first failure
// and after one. Both are decided by the code alone.
struct Decision {
  int http_status;
  bool retry_first;
  bool retry_later;
};

const std::map<StatusCode, Decision>& Decisions() {
  static const auto* decisions = new std::map<StatusCode, Decision>{
      {StatusCode::kOk, {200, false, false}},
      {StatusCode::kCancelled, {499, false, false}},
      {StatusCode::kInvalidArgument, {400, false, false}},
      {StatusCode::kDeadlineExceeded, {504, true, true}},
      {StatusCode::kNotFound, {404, false, false}},
      {StatusCode::kAlreadyExists, {409, false, false}},
      {StatusCode::kFailedPrecondition, {409, false, false}},
      {StatusCode::kResourceExhausted, {413, false, false}},
      {StatusCode::kUnimplemented, {501, false, false}},
      {StatusCode::kUnavailable, {503, true, true}},
      {StatusCode::kInternal, {500, true, true}},
      {StatusCode::kDataLoss, {500, true, true}},
      {StatusCode::kUnauthenticated, {401, false, false}},
      {StatusCode::kPermissionDenied, {403, false, false}},
      {StatusCode::kAborted, {409, true, true}},
      {StatusCode::kInvalidContent, {422, false, false}},
      {StatusCode::kUnsupportedFormat, {415, false, false}},
      {StatusCode::kParserFailed, {422, true, false}},
      {StatusCode::kRateLimited, {429, true, true}},
      {StatusCode::kDiskFull, {507, true, true}},
  };
  return *decisions;
}

TEST(ProblemTest, EveryCodeHasOneHttpStatusAndOneRetryDecision) {
  int codes = 0;
  for (int value = 0; core::StatusCodeName(static_cast<StatusCode>(value)) != "UNKNOWN"; ++value) {
    const auto code = static_cast<StatusCode>(value);
    SCOPED_TRACE(std::string(core::StatusCodeName(code)));
    ++codes;
    const auto decision = Decisions().find(code);
    ASSERT_NE(decision, Decisions().end()) << "a code without a row in this table";
    // Any reason: it decides nothing.
    for (const char* reason : {"", "x", "zero_volume", "parser_crashed", "disk_full"}) {
      const core::Status status(code, reason, "message");
      EXPECT_EQ(HttpStatusFor(status), decision->second.http_status) << reason;
      EXPECT_EQ(jobs::Retryable(status, 0), decision->second.retry_first) << reason;
      EXPECT_EQ(jobs::Retryable(status, 1), decision->second.retry_later) << reason;
      EXPECT_EQ(jobs::Retryable(status, 3), decision->second.retry_later) << reason;
    }
  }
  EXPECT_EQ(codes, static_cast<int>(Decisions().size()));
}

TEST(ProblemTest, TheReasonNamesTheProblemAndTheCodeItsStatus) {
  const Problem problem =
      ProblemFor(core::InvalidContentError("zero_volume", "the mesh encloses no volume"));
  EXPECT_EQ(problem.status, 422);
  EXPECT_EQ(problem.title, "Unprocessable Content");
  EXPECT_EQ(problem.type, "urn:posedb:problem:zero_volume");
  EXPECT_EQ(problem.detail, "the mesh encloses no volume");
  EXPECT_EQ(ProblemBody(problem),
            R"({"type":"urn:posedb:problem:zero_volume","title":"Unprocessable Content",)"
            R"("status":422,"detail":"the mesh encloses no volume"})");
  EXPECT_EQ(ProblemFor(core::UnauthenticatedError("", "no key")).type, "urn:posedb:problem:error");
}

}  // namespace
}  // namespace posedb::api
