// Errors as values. Library code never throws on bad input from outside; it
// returns Result<T> whose Error carries a typed code and a message a user can act
// on ("bvh: walk.bvh: line 213: expected 'CHANNELS', found 'CHANELS'").
#pragma once

#include <string>
#include <utility>
#include <variant>

namespace mg {

enum class ErrorCode {
  kInvalidArgument,    // a request or parameter is out of range / malformed
  kParse,              // a file or document does not follow its grammar
  kNotFound,           // a named thing (clip, graph, file, joint) does not exist
  kIo,                 // the operating system refused a read or write
  kCorrupt,            // a file we wrote fails its magic / version / checksum
  kUnsatisfiable,      // constraints cannot be met (search found no valid walk)
  kFailedPrecondition, // the operation needs a state that is not there yet
  kCancelled,          // stopped on request
  kInternal,           // a bug: should never happen
};

const char* ErrorCodeName(ErrorCode code);  // "invalid_argument", "parse", ...

struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;  // what a user reads: the whole error, field first when there is one
  // An error about one input field: the field's path in its document ("path[3]",
  // "start.clip", "constraints.poses[0].time_s"; empty when the error is about no one
  // field) and what is wrong with it; message is then field + ": " + detail. Callers
  // that name the field differently (the CLI's constraints file) compose from these.
  std::string field;
  std::string detail;
};

inline Error MakeError(ErrorCode code, std::string message) { return Error{code, std::move(message), {}, {}}; }
inline Error MakeFieldError(ErrorCode code, std::string field, std::string detail) {
  std::string message = field + ": " + detail;
  return Error{code, std::move(message), std::move(field), std::move(detail)};
}

// Result<T>: either a T or an Error. Check ok() before value().
template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}            // NOLINT: implicit by design
  Result(Error error) : v_(std::move(error)) {}        // NOLINT
  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  T& value() & { return std::get<0>(v_); }
  const T& value() const& { return std::get<0>(v_); }
  T&& value() && { return std::get<0>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  const Error& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

// Status: success or an Error.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Error error) : ok_(false), error_(std::move(error)) {}  // NOLINT
  static Status Ok() { return Status(); }
  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const { return error_; }

 private:
  bool ok_ = true;
  Error error_;
};

}  // namespace mg

// Propagate an error from an expression yielding Result/Status.
#define MG_RETURN_IF_ERROR(expr)                     \
  do {                                               \
    auto mg_status_ = (expr);                        \
    if (!mg_status_.ok()) return mg_status_.error(); \
  } while (0)
