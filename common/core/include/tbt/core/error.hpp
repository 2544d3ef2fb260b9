#pragma once
// Errors the caller must handle come back as values (std::expected); contract violations
// (programming errors) fail loudly with an exception or abort instead.
#include <expected>
#include <string>
#include <utility>

namespace tbt {

struct Error {
  std::string message;
};

template <class T>
using Result = std::expected<T, Error>;

inline std::unexpected<Error> make_error(std::string message) {
  return std::unexpected<Error>(Error{std::move(message)});
}

}  // namespace tbt
