// Helpers for the tests: a temporary folder per test, and writing small files.
#pragma once

#include <filesystem>
#include <string>

namespace softmarch::test {

// A fresh folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string write(const std::string& name, const std::string& content) const;

 private:
  std::filesystem::path dir_;
};

// The ../shared folder (anchors), or "" when absent (tests using it skip with a message).
std::string shared_dir();

}  // namespace softmarch::test
