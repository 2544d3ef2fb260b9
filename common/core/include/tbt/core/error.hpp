#pragma once
// Errors the caller must handle come back as values (tbt::Result, a std::expected that cannot be
// ignored); contract violations (programming errors) fail loudly with an exception or abort.
//
// An error has a code, for the caller to decide on (an HTTP status, an exit status, a skip), and
// a message for the user that says what and where.
#include <cstdint>
#include <expected>
#include <string>
#include <utility>

namespace tbt {

enum class ErrorCode : std::uint8_t {
  kInvalidArgument,     // the input is malformed: a value, a name, a file's content, an option
  kOutOfRange,          // well-formed, but past what there is: a joint or sensor the robot lacks,
                        // a value beyond a joint's limit, a keyframe index past the end
  kNotFound,            // what was named does not exist
  kFailedPrecondition,  // not now: the state does not allow it (paused first, pedal held, ...)
  kUnavailable,         // a resource or peer cannot be reached or opened now (file, socket, bus)
  kUnsupported,         // this machine cannot do it at all (no CAN in the kernel)
  kDeadlineExceeded,    // a peer did not answer in time
  kDataLoss,            // written data may be lost or a stored file is damaged
  kInternal,            // a bug or an unexpected failure of a library
};

inline const char* to_string(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
      return "invalid argument";
    case ErrorCode::kOutOfRange:
      return "out of range";
    case ErrorCode::kNotFound:
      return "not found";
    case ErrorCode::kFailedPrecondition:
      return "failed precondition";
    case ErrorCode::kUnavailable:
      return "unavailable";
    case ErrorCode::kUnsupported:
      return "unsupported";
    case ErrorCode::kDeadlineExceeded:
      return "deadline exceeded";
    case ErrorCode::kDataLoss:
      return "data loss";
    case ErrorCode::kInternal:
      return "internal";
  }
  return "internal";
}

struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;
};

// std::expected<T, Error>, whose result must be looked at.
template <class T>
class [[nodiscard]] Result : public std::expected<T, Error> {
 public:
  using std::expected<T, Error>::expected;
  Result(std::expected<T, Error> e) : std::expected<T, Error>(std::move(e)) {}  // NOLINT
};

inline std::unexpected<Error> make_error(ErrorCode code, std::string message) {
  return std::unexpected<Error>(Error{code, std::move(message)});
}
// Most errors are wrong input; say so when it is something else.
inline std::unexpected<Error> make_error(std::string message) {
  return make_error(ErrorCode::kInvalidArgument, std::move(message));
}

}  // namespace tbt

// Evaluates `expr` (a Result); on error returns it from the enclosing function, else declares
// `var` holding the value: TBT_TRY(file, open(path));
#define TBT_TRY(var, expr)                                                      \
  auto var##_result_ = (expr);                                                  \
  if (!var##_result_) return std::unexpected(std::move(var##_result_).error()); \
  auto var = std::move(*var##_result_)
