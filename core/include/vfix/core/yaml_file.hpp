#pragma once
// YAML files read strictly: text only, duplicate keys refused, unknown top-level sections refused
// with the valid ones listed; every error names the file and line. Include only where yaml-cpp
// is linked (the task file, live.yaml, camera_info).

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace vfix::core {

inline std::string yaml_where(const std::string& source, const YAML::Node& node) {
  const YAML::Mark m = node.Mark();
  return m.line >= 0 ? source + ":" + std::to_string(m.line + 1) : source;
}

// Every mapping below `node`: a key given twice is an error (yaml-cpp keeps the first silently).
inline void refuse_duplicate_keys(const YAML::Node& node, const std::string& source, const std::string& path = "") {
  if (node.IsMap()) {
    std::set<std::string> seen;
    for (const auto& kv : node) {
      const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : std::string("(a non-scalar key)");
      const std::string field = path.empty() ? key : path + "." + key;
      if (!seen.insert(key).second)
        throw std::runtime_error(yaml_where(source, kv.first) + ": " + field + " is given twice (each key once)");
      refuse_duplicate_keys(kv.second, source, field);
    }
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i)
      refuse_duplicate_keys(node[i], source, path + "[" + std::to_string(i) + "]");
  }
}

/// Parses `text` (from `source`, for messages). Refuses bytes no text file holds, YAML errors,
/// duplicate keys and, when `sections` is not empty, top-level keys not among them.
inline YAML::Node parse_yaml_strictly(const std::string& text, const std::string& source,
                                      const std::vector<std::string>& sections) {
  for (std::size_t i = 0; i < text.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c == 0 || (c < 0x20 && c != '\n' && c != '\r' && c != '\t') || c == 0x7f) {
      const std::size_t line = 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + i, '\n'));
      throw std::runtime_error(source + ":" + std::to_string(line) + ": not a text file (byte " + std::to_string(c) +
                               " at offset " + std::to_string(i) + "); expected YAML");
    }
  }
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(source + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML (" + e.msg + ")");
  }
  refuse_duplicate_keys(root, source);
  if (!sections.empty() && root.IsMap()) {
    for (const auto& kv : root) {
      const std::string key = kv.first.Scalar();
      bool known = false;
      std::string list;
      for (const std::string& s : sections) {
        known = known || s == key;
        list += (list.empty() ? "" : ", ") + s;
      }
      if (!known)
        throw std::runtime_error(yaml_where(source, kv.first) + ": unknown section '" + key + "' (valid: " + list +
                                 ")");
    }
  }
  return root;
}

/// Reads a whole file for parse_yaml_strictly; an error names it.
inline std::string read_text_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace vfix::core
