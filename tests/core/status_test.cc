#include "core/status.h"

#include <set>
#include <string_view>

#include <gtest/gtest.h>

#include "core/result.h"

namespace posedb::core {
namespace {

Result<int> Half(int value) {
  if (value % 2 != 0)
    return InvalidArgumentError("odd", "value " + std::to_string(value) + " is odd");
  return value / 2;
}

Result<int> Quarter(int value) {
  POSEDB_ASSIGN_OR_RETURN(const int half, Half(value));
  POSEDB_ASSIGN_OR_RETURN(const int quarter, Half(half));
  return quarter;
}

Status CheckPositive(int value) {
  if (value <= 0) return FailedPreconditionError("not_positive", "must be positive");
  return OkStatus();
}

Status CheckBoth(int a, int b) {
  POSEDB_RETURN_IF_ERROR(CheckPositive(a));
  POSEDB_RETURN_IF_ERROR(CheckPositive(b));
  return OkStatus();
}

TEST(StatusTest, DefaultIsOkAndPrintsOk) {
  Status status;
  EXPECT_TRUE(status.ok());
  EXPECT_EQ(status.ToString(), "OK");
}

TEST(StatusTest, ErrorCarriesCodeReasonAndMessage) {
  const Status status = NotFoundError("model", "no model 7");
  EXPECT_FALSE(status.ok());
  EXPECT_EQ(status.code(), StatusCode::kNotFound);
  EXPECT_EQ(status.reason(), "model");
  EXPECT_EQ(status.ToString(), "NOT_FOUND (model): no model 7");
  EXPECT_EQ(status.WithContext("GET /v1/models/7").message(), "GET /v1/models/7: no model 7");
}

TEST(StatusTest, EveryCodeHasItsOwnName) {
  std::set<std::string_view> names;
  int value = 0;
  for (; StatusCodeName(static_cast<StatusCode>(value)) != "UNKNOWN"; ++value) {
    EXPECT_TRUE(names.insert(StatusCodeName(static_cast<StatusCode>(value))).second) << value;
  }
  EXPECT_EQ(value, static_cast<int>(StatusCode::kDiskFull) + 1);
  EXPECT_EQ(UnauthenticatedError("unauthenticated", "no key").ToString(),
            "UNAUTHENTICATED (unauthenticated): no key");
  EXPECT_EQ(InvalidContentError("zero_volume", "flat").code(), StatusCode::kInvalidContent);
  EXPECT_EQ(ParserFailedError("parser_crashed", "x").code(), StatusCode::kParserFailed);
}

TEST(ResultTest, AssignOrReturnPropagatesTheFirstError) {
  ASSERT_TRUE(Quarter(12).ok());
  EXPECT_EQ(*Quarter(12), 3);
  const Result<int> odd = Quarter(6);
  ASSERT_FALSE(odd.ok());
  EXPECT_EQ(odd.status().reason(), "odd");
  EXPECT_EQ(odd.status().message(), "value 3 is odd");
}

TEST(ResultTest, ReturnIfErrorStopsAtTheFirstFailure) {
  EXPECT_TRUE(CheckBoth(1, 2).ok());
  EXPECT_EQ(CheckBoth(1, -2).code(), StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace posedb::core
