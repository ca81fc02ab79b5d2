#include "test_files.hpp"

#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace vfix::test {

std::string write_temp_file(const std::string& name, const std::string& text) {
  // One folder per process: CTest runs tests in parallel processes that may write the same name.
  const auto dir = std::filesystem::temp_directory_path() / ("vfix_tests_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / name).string();
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error("write_temp_file: cannot write " + path);
  return path;
}

}  // namespace vfix::test
