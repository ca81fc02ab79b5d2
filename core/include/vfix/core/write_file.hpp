#pragma once
// Output files written whole: to a temporary name beside the target, then renamed over it, so a
// reader never sees half a file and a failed write never leaves an old or partial file looking
// current. Every failure throws std::runtime_error naming the file.

#include <unistd.h>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>

namespace vfix::core {

/// Calls write(temporary_path) to produce the file (any writer: an ofstream, cv::FileStorage,
/// cv::imwrite, ...), checks that it exists, then renames it to `path`.
/// The temporary name keeps the extension (writers such as cv::FileStorage choose the format by
/// it): DIR/name.tmpPID.ext.
inline void write_file_whole(const std::string& path, const std::function<void(const std::string&)>& write) {
  const std::size_t slash = path.find_last_of('/');
  const std::size_t dot = path.find_last_of('.');
  const bool has_extension = dot != std::string::npos && (slash == std::string::npos || dot > slash + 1);
  const std::string marker = ".tmp" + std::to_string(::getpid());
  const std::string tmp = has_extension ? path.substr(0, dot) + marker + path.substr(dot) : path + marker;
  try {
    write(tmp);
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot write (" + why + ")");
  }
}

/// Writes `content` to `path` whole.
inline void write_file_whole(const std::string& path, const std::string& content) {
  write_file_whole(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw std::runtime_error(path + ": cannot write (" + std::strerror(errno) + ")");
    out << content;
    out.close();
    if (!out) throw std::runtime_error(path + ": cannot write (disk full?)");
  });
}

}  // namespace vfix::core
