#include "core/error.h"

namespace softmarch {

namespace {
std::string format(const std::string& file, std::size_t line, const std::string& pointer,
                   const std::string& message) {
  std::string s = file.empty() ? std::string("<input>") : file;
  if (line > 0) s += ":" + std::to_string(line);
  s += ": ";
  if (!pointer.empty()) s += pointer + ": ";
  return s + message;
}
}  // namespace

InputError::InputError(std::string file, std::size_t line, std::string pointer, std::string message)
    : std::runtime_error(format(file, line, pointer, message)),
      file_(std::move(file)),
      pointer_(std::move(pointer)),
      message_(std::move(message)),
      line_(line) {}

}  // namespace softmarch
