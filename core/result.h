#pragma once

#include <cassert>
#include <type_traits>
#include <utility>
#include <variant>

#include "core/status.h"

// Result<T>: a T or the error Status explaining why there is none (absl::StatusOr's shape).
namespace posedb::core {

template <typename T>
class [[nodiscard]] Result {
  static_assert(!std::is_same_v<std::decay_t<T>, Status>, "Result<Status> makes no sense");

 public:
  // An error result. `status` must not be ok.
  Result(Status status) : value_(std::move(status)) {  // NOLINT(google-explicit-constructor)
    assert(!std::get<Status>(value_).ok());
  }
  Result(T value) : value_(std::move(value)) {}  // NOLINT(google-explicit-constructor)

  bool ok() const { return std::holds_alternative<T>(value_); }

  // The error, or OkStatus() when there is a value.
  Status status() const { return ok() ? OkStatus() : std::get<Status>(value_); }

  // The value; callers check ok() first.
  const T& value() const& { return std::get<T>(value_); }
  T& value() & { return std::get<T>(value_); }
  T&& value() && { return std::get<T>(std::move(value_)); }

  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

 private:
  std::variant<Status, T> value_;
};

}  // namespace posedb::core

// `lhs = value of rexpr` or return its error from the enclosing function.
#define POSEDB_ASSIGN_OR_RETURN(lhs, rexpr) \
  POSEDB_ASSIGN_OR_RETURN_IMPL_(POSEDB_STATUS_CONCAT_(posedb_result_, __LINE__), lhs, rexpr)

#define POSEDB_ASSIGN_OR_RETURN_IMPL_(result, lhs, rexpr) \
  auto result = (rexpr);                                  \
  if (!result.ok()) return result.status();               \
  lhs = std::move(result).value()
