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
  InvalidInput,  // malformed, truncated or hostile input data
  Unsupported,   // well-formed but a feature pare does not handle
  IoError,       // the operating system refused (open, write, rename, disk full)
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
  Result(T value) : value_(std::move(value)) {}          // NOLINT: implicit by design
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

// The Status of a Status or of a Result<T>, for the macros below.
inline const Status& status_of(const Status& s) { return s; }
template <typename T>
const Status& status_of(const Result<T>& r) {
  return r.status();
}

}  // namespace pare

// Error propagation that reads forwards, as Draco's DRACO_RETURN_IF_ERROR and
// Abseil's status macros do:
//   PARE_RETURN_IF_ERROR(write_header(out));          // a Status or a Result
//   PARE_ASSIGN_OR_RETURN(Mesh mesh, read_mesh(path));  // declares or assigns
// Both return the failure from the enclosing function, which returns a Status
// or any Result<U>.
#define PARE_RETURN_IF_ERROR(expr)                                                                 \
  do {                                                                                             \
    if (::pare::Status pare_status_ = ::pare::status_of(expr); !pare_status_) return pare_status_; \
  } while (false)

#define PARE_STATUS_CONCAT_INNER_(a, b) a##b
#define PARE_STATUS_CONCAT_(a, b) PARE_STATUS_CONCAT_INNER_(a, b)
#define PARE_ASSIGN_OR_RETURN(lhs, expr) \
  PARE_ASSIGN_OR_RETURN_IMPL_(PARE_STATUS_CONCAT_(pare_result_, __LINE__), lhs, expr)
// note: `lhs` may be a declaration ("Mesh m"), so it cannot be parenthesized.
// NOLINTBEGIN(bugprone-macro-parentheses)
#define PARE_ASSIGN_OR_RETURN_IMPL_(result, lhs, expr) \
  auto result = (expr);                                \
  if (!result) return result.status();                 \
  lhs = std::move(result).value()
// NOLINTEND(bugprone-macro-parentheses)
