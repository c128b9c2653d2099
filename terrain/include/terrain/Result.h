#pragma once
// Result<T>: a value or an error message. Errors that cross a module boundary
// travel as values; messages name the file, the tile and what was expected.

#include <cassert>
#include <string>
#include <utility>
#include <variant>

namespace terrain {

struct Error {
  std::string message;
};

template <typename T> class [[nodiscard]] Result {
public:
  Result(T value) : state_(std::move(value)) {}
  Result(Error error) : state_(std::move(error)) {}

  bool ok() const { return std::holds_alternative<T>(state_); }
  explicit operator bool() const { return ok(); }

  T& value() & {
    assert(ok());
    return std::get<T>(state_);
  }
  const T& value() const& {
    assert(ok());
    return std::get<T>(state_);
  }
  T&& value() && {
    assert(ok());
    return std::get<T>(std::move(state_));
  }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

  const std::string& error() const {
    assert(!ok());
    return std::get<Error>(state_).message;
  }

private:
  std::variant<T, Error> state_;
};

// Result<void>: success or an error message.
template <> class [[nodiscard]] Result<void> {
public:
  Result() = default;
  Result(Error error) : error_(std::move(error.message)), failed_(true) {}

  bool ok() const { return !failed_; }
  explicit operator bool() const { return ok(); }
  const std::string& error() const {
    assert(failed_);
    return error_;
  }

private:
  std::string error_;
  bool failed_ = false;
};

inline Error fail(std::string message) { return Error{std::move(message)}; }

} // namespace terrain
