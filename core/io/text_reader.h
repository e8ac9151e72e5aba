// softmarch/core/io/text_reader.h — a line-oriented tokenizer for the text formats softmarch
// reads itself (.xyz, TetGen .node/.ele/.face). It knows the file and line of every token, so
// errors say where; it refuses missing files, directories, and non-finite numbers.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace softmarch::io {

// Reads a whole file. Throws InputError when it does not exist, is a directory, or cannot be read.
std::string read_file(const std::string& path);

class TextReader {
 public:
  explicit TextReader(std::string path);  // reads the file; '#' starts a comment

  // Advances to the next line that has tokens; false at end of file.
  bool next_line();
  std::size_t line() const { return line_no_; }
  const std::vector<std::string_view>& tokens() const { return tokens_; }
  const std::string& path() const { return path_; }

  // Token i of the current line as a number; throws with file:line on a bad or non-finite value.
  double real(std::size_t i, const char* what) const;
  long long integer(std::size_t i, const char* what) const;
  // Throws InputError at the current line.
  [[noreturn]] void fail(const std::string& message) const;
  // Expects another line with tokens; throws "unexpected end of file: expected WHAT".
  void expect_line(const std::string& what);

 private:
  std::string path_, text_;
  std::size_t pos_ = 0, line_no_ = 0;
  std::vector<std::string_view> tokens_;
};

}  // namespace softmarch::io
