#pragma once
// The task file's top-level sections: each module reads its own, and both refuse any other.

#include <string>
#include <vector>

namespace vfix::constraints {

/// fixtures: the virtual fixtures (constraints' TaskConfig); perception: the detector.
inline const std::vector<std::string>& task_file_sections() {
  static const std::vector<std::string> sections{"fixtures", "perception"};
  return sections;
}

}  // namespace vfix::constraints
