#pragma once

#include <string>

namespace vfix::test {

/// Writes `text` to a file of that name in a temporary folder of the tests; returns its path.
std::string write_temp_file(const std::string& name, const std::string& text);

}  // namespace vfix::test
