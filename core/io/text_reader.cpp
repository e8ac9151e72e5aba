#include "core/io/text_reader.h"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace softmarch::io {

std::string read_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw InputError(path, 0, "file does not exist");
  if (fs::is_directory(st)) throw InputError(path, 0, "is a directory, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot be opened for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path, 0, "read error");
  return ss.str();
}

TextReader::TextReader(std::string path) : path_(std::move(path)), text_(read_file(path_)) {}

bool TextReader::next_line() {
  while (pos_ < text_.size()) {
    std::size_t end = text_.find('\n', pos_);
    if (end == std::string::npos) end = text_.size();
    std::string_view line(text_.data() + pos_, end - pos_);
    pos_ = end + 1;
    ++line_no_;
    if (const auto hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    tokens_.clear();
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r' || line[i] == ','))
        ++i;
      const std::size_t start = i;
      while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r' && line[i] != ',')
        ++i;
      if (i > start) tokens_.push_back(line.substr(start, i - start));
    }
    if (!tokens_.empty()) return true;
  }
  tokens_.clear();
  return false;
}

void TextReader::fail(const std::string& message) const { throw InputError(path_, line_no_, message); }

void TextReader::expect_line(const std::string& what) {
  if (!next_line()) throw InputError(path_, line_no_, "unexpected end of file: expected " + what);
}

double TextReader::real(std::size_t i, const char* what) const {
  if (i >= tokens_.size())
    fail(std::string("expected ") + what + " (column " + std::to_string(i + 1) + "), the line has only " +
         std::to_string(tokens_.size()) + " values");
  const std::string_view tok = tokens_[i];
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  if (ec != std::errc() || ptr != tok.data() + tok.size())
    fail(std::string("expected a number for ") + what + ", got '" + std::string(tok) + "'");
  if (!std::isfinite(v)) fail(std::string(what) + " is not finite ('" + std::string(tok) + "')");
  return v;
}

long long TextReader::integer(std::size_t i, const char* what) const {
  if (i >= tokens_.size())
    fail(std::string("expected ") + what + " (column " + std::to_string(i + 1) + "), the line has only " +
         std::to_string(tokens_.size()) + " values");
  const std::string_view tok = tokens_[i];
  long long v = 0;
  const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  if (ec != std::errc() || ptr != tok.data() + tok.size())
    fail(std::string("expected an integer for ") + what + ", got '" + std::string(tok) + "'");
  return v;
}

}  // namespace softmarch::io
