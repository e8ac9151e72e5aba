#include "test_util.h"

#include <fstream>
#include <random>

namespace softmarch::test {

TempDir::TempDir() {
  std::random_device rd;
  dir_ = std::filesystem::temp_directory_path() / ("softmarch-test-" + std::to_string(rd()) + std::to_string(rd()));
  std::filesystem::create_directories(dir_);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(dir_, ec);
}

std::string TempDir::write(const std::string& name, const std::string& content) const {
  const std::string p = path(name);
  std::ofstream(p, std::ios::binary) << content;
  return p;
}

std::string shared_dir() {
  const std::string d = SOFTMARCH_SHARED_DIR;
  return std::filesystem::is_directory(d) ? d : std::string();
}

}  // namespace softmarch::test
