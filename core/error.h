// softmarch/core/error.h — errors for bad input. Every reader throws InputError naming the file
// and the line (text formats) or the JSON pointer (scenes, cases), and what it expected. The CLI
// turns an InputError into a message on stderr and exit code 2.
#pragma once

#include <stdexcept>
#include <string>

namespace softmarch {

class InputError : public std::runtime_error {
 public:
  // file: the path as given; line: 1-based, 0 when not applicable; pointer: JSON pointer or "".
  InputError(std::string file, std::size_t line, std::string pointer, std::string message);
  InputError(std::string file, std::size_t line, std::string message)
      : InputError(std::move(file), line, "", std::move(message)) {}

  const std::string& file() const { return file_; }
  std::size_t line() const { return line_; }
  const std::string& pointer() const { return pointer_; }
  const std::string& message() const { return message_; }

 private:
  std::string file_, pointer_, message_;
  std::size_t line_;
};

// A usage error on the command line (unknown flag, missing argument): exit code 2 as well.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Numerical trouble detected at run time (NaN, inverted elements, step caps): reported, never hidden.
class NumericalError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace softmarch
