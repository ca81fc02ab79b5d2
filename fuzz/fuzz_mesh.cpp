// vfix's checks of a mesh file before assimp reads it (size, text formats' bytes, PLY header and
// counts, binary STL count). assimp itself hangs or aborts on some hostile files that pass them
// (fuzz/known_limits/assimp/, docs/fuzzing.md): what it does is its own. The first byte picks
// the format by the file's extension.
#include <cstddef>
#include <cstdint>
#include <exception>

#include "common.hpp"
#include "vfix/constraints/triangle_mesh.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const char* extensions[] = {"stl", "ply", "obj"};
  const std::string path = vfix::fuzz::as_file(data + 1, size - 1, std::string("model.") + extensions[data[0] % 3]);
  try {
    vfix::constraints::check_mesh_file(path);
  } catch (const std::exception&) {
  }
  return 0;
}
