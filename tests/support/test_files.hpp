#pragma once

#include <string>

namespace vfix::test {

/// Writes `text` to a file of that name in this process's temporary folder; returns its path.
std::string write_temp_file(const std::string& name, const std::string& text);

}  // namespace vfix::test
