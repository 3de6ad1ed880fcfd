// One error style for io, partition and server: a Status (ok, or a code and a
// message that names the file and the place in it) and Result<T>.
// Untrusted input never asserts; it returns one of these.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace pare {

enum class ErrorCode {
  Ok = 0,
  InvalidInput,   // malformed, truncated or hostile input data
  Unsupported,    // well-formed but a feature pare does not handle
  IoError,        // the operating system refused (open, write, rename, disk full)
  InvalidArgument,
  Cancelled,
  Internal,
};

class Status {
 public:
  Status() = default;
  Status(ErrorCode code, std::string message) : code_(code), message_(std::move(message)) {}
  static Status ok() { return {}; }

  bool is_ok() const { return code_ == ErrorCode::Ok; }
  explicit operator bool() const { return is_ok(); }
  ErrorCode code() const { return code_; }
  const std::string& message() const { return message_; }

 private:
  ErrorCode code_ = ErrorCode::Ok;
  std::string message_;
};

template <typename T>
class Result {
 public:
  Result(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  Result(Status status) : status_(std::move(status)) {}  // NOLINT
  bool is_ok() const { return value_.has_value(); }
  explicit operator bool() const { return is_ok(); }
  const Status& status() const { return status_; }
  T& value() & { return *value_; }
  const T& value() const& { return *value_; }
  T&& value() && { return std::move(*value_); }
  T* operator->() { return &*value_; }
  const T* operator->() const { return &*value_; }
  T& operator*() { return *value_; }

 private:
  std::optional<T> value_;
  Status status_;
};

}  // namespace pare
