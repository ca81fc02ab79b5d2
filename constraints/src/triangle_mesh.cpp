#include "vfix/constraints/triangle_mesh.hpp"

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Importer.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

namespace vfix::constraints {

Eigen::Vector3d TriangleMesh::min_corner() const {
  Eigen::Vector3d lo = vertices_m.front();
  for (const auto& v : vertices_m) lo = lo.cwiseMin(v);
  return lo;
}

Eigen::Vector3d TriangleMesh::max_corner() const {
  Eigen::Vector3d hi = vertices_m.front();
  for (const auto& v : vertices_m) hi = hi.cwiseMax(v);
  return hi;
}

std::size_t TriangleMesh::open_edge_count() const {
  std::unordered_map<std::uint64_t, int> uses;
  uses.reserve(triangles.size() * 3);
  for (const auto& t : triangles) {
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint64_t>(std::min(t[k], t[(k + 1) % 3]));
      const auto b = static_cast<std::uint64_t>(std::max(t[k], t[(k + 1) % 3]));
      ++uses[(a << 32) | b];
    }
  }
  return static_cast<std::size_t>(
      std::count_if(uses.begin(), uses.end(), [](const auto& kv) { return kv.second != 2; }));
}

void TriangleMesh::validate_closed(const std::string& what) const {
  if (vertices_m.empty() || triangles.empty()) throw std::invalid_argument(what + ": mesh has no triangles");
  const int n = static_cast<int>(vertices_m.size());
  for (const auto& v : vertices_m) {
    if (!v.allFinite()) throw std::invalid_argument(what + ": mesh has a non-finite vertex");
  }
  for (const auto& t : triangles) {
    if ((t.array() < 0).any() || (t.array() >= n).any()) {
      throw std::invalid_argument(what + ": triangle index out of range (mesh has " + std::to_string(n) + " vertices)");
    }
  }
  if (((max_corner() - min_corner()).array() <= 0.0).any()) {
    throw std::invalid_argument(what + ": mesh is flat (zero extent along an axis)");
  }
  const std::size_t open = open_edge_count();
  if (open != 0) {
    throw std::invalid_argument(what + ": mesh is not closed (" + std::to_string(open) +
                                " edges not shared by exactly two triangles); a mesh fixture needs a watertight mesh");
  }
}

// What assimp takes a long time over, or allocates for, on a hostile file is refused first where a
// look at the bytes can tell: a file larger than any CAD model here, a binary STL whose triangle
// count disagrees with its size, a PLY whose header does not end or claims more elements than the
// file has bytes.
void check_mesh_file(const std::string& path) {
  constexpr std::uintmax_t kMaxMeshFileBytes = 256u << 20;
  const std::uintmax_t size = std::filesystem::file_size(path);
  auto fail = [&](const std::string& why) { throw std::runtime_error("mesh file " + path + ": " + why); };
  if (size > kMaxMeshFileBytes) fail(std::to_string(size) + " bytes; at most 256 MiB");
  std::ifstream in(path, std::ios::binary);
  std::string head(static_cast<std::size_t>(std::min<std::uintmax_t>(size, 65536)), '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  std::string lower = head.substr(0, 5);
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  // A text format (ASCII PLY, OBJ, ASCII STL) holds text only: assimp 5.2 aborts on some binary
  // bytes in an ASCII PLY's faces (an assertion compiled into Debian's build).
  const bool ascii_ply = head.compare(0, 3, "ply") == 0 && head.find("format ascii") != std::string::npos;
  const bool text_format = ascii_ply || lower == "solid" ||
                           (path.size() > 4 && (path.compare(path.size() - 4, 4, ".obj") == 0 ||
                                                path.compare(path.size() - 4, 4, ".OBJ") == 0));
  if (text_format) {
    std::ifstream all(path, std::ios::binary);
    std::size_t offset = 0;
    for (char c; all.get(c); ++offset) {
      const unsigned char u = static_cast<unsigned char>(c);
      if (u >= 0x80 || (u < 0x20 && u != '\n' && u != '\r' && u != '\t'))
        fail("a text mesh format with a binary byte (" + std::to_string(u) + ") at offset " + std::to_string(offset));
    }
  }
  if (head.compare(0, 3, "ply") == 0) {
    const std::size_t end = head.find("end_header");
    if (end == std::string::npos ||
        (head.compare(end, 11, "end_header\n") != 0 && head.compare(end, 12, "end_header\r\n") != 0))
      fail("a PLY header without an end_header line in its first 64 KiB");
    std::istringstream lines(head.substr(0, end));
    for (std::string line; std::getline(lines, line);) {
      std::istringstream words(line);
      std::string keyword, name;
      unsigned long long count = 0;
      if (words >> keyword >> name >> count && keyword == "element" && count > size)
        fail("PLY element '" + name + "' claims " + std::to_string(count) + " entries in a file of " +
             std::to_string(size) + " bytes");
    }
  } else if (lower != "solid" && size >= 84 && path.size() > 4 &&
             (path.compare(path.size() - 4, 4, ".stl") == 0 || path.compare(path.size() - 4, 4, ".STL") == 0)) {
    std::uint32_t triangles = 0;
    std::memcpy(&triangles, head.data() + 80, sizeof triangles);
    if (84 + 50ull * triangles != size)
      fail("a binary STL of " + std::to_string(triangles) + " triangles must be " +
           std::to_string(84 + 50ull * triangles) + " bytes, not " + std::to_string(size));
  }
}

TriangleMesh load_triangle_mesh(const std::string& path, double scale) {
  if (!std::filesystem::exists(path)) throw std::runtime_error("mesh file " + path + ": no such file");
  if (!std::isfinite(scale) || scale <= 0.0) throw std::runtime_error("mesh file " + path + ": scale must be > 0");
  check_mesh_file(path);
  Assimp::Importer importer;
  // assimp only reads and validates (every index in range); vfix does the rest itself: Debian's
  // assimp 5.2 aborts (compiled-in assertions) or faults in its Triangulate and other
  // post-processing steps on malformed faces.
  const aiScene* scene = importer.ReadFile(path, aiProcess_ValidateDataStructure);
  if (scene == nullptr) {
    throw std::runtime_error("mesh file " + path + ": cannot read it (" + importer.GetErrorString() + ")");
  }
  // Vertices are welded by exact position (a format with one normal per face, STL, repeats each
  // corner): a closed surface stays closed. Each mesh is placed by its nodes' transforms.
  TriangleMesh mesh;
  std::map<std::array<float, 3>, int> index_of;
  const auto add_mesh = [&](const aiMesh* in, const aiMatrix4x4& to_root) {
    std::vector<int> welded(in->mNumVertices);
    for (unsigned v = 0; v < in->mNumVertices; ++v) {
      const aiVector3D p = to_root * in->mVertices[v];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
        throw std::runtime_error("mesh file " + path + ": vertex " + std::to_string(v) + " is not finite");
      auto [it, fresh] = index_of.try_emplace({p.x, p.y, p.z}, static_cast<int>(mesh.vertices_m.size()));
      if (fresh) mesh.vertices_m.emplace_back(scale * p.x, scale * p.y, scale * p.z);
      welded[v] = it->second;
    }
    for (unsigned f = 0; f < in->mNumFaces; ++f) {
      const aiFace& face = in->mFaces[f];
      bool in_range = true;
      for (unsigned i = 0; i < face.mNumIndices; ++i) in_range = in_range && face.mIndices[i] < in->mNumVertices;
      if (!in_range) throw std::runtime_error("mesh file " + path + ": a face refers to a vertex that does not exist");
      // Points and lines carry no surface; a polygon becomes a fan (exact for the convex faces CAD
      // exports write).
      for (unsigned i = 2; i < face.mNumIndices; ++i)
        mesh.triangles.emplace_back(welded[face.mIndices[0]], welded[face.mIndices[i - 1]], welded[face.mIndices[i]]);
    }
  };
  // The node tree, iteratively (a hostile file may nest deeply); each node's meshes in its frame.
  std::vector<std::pair<const aiNode*, aiMatrix4x4>> nodes;
  if (scene->mRootNode) nodes.emplace_back(scene->mRootNode, scene->mRootNode->mTransformation);
  std::vector<bool> placed(scene->mNumMeshes, false);
  while (!nodes.empty()) {
    const auto [node, to_root] = nodes.back();
    nodes.pop_back();
    for (unsigned k = 0; k < node->mNumMeshes; ++k) {
      const unsigned m = node->mMeshes[k];
      if (m >= scene->mNumMeshes) throw std::runtime_error("mesh file " + path + ": a node refers to a missing mesh");
      add_mesh(scene->mMeshes[m], to_root);
      placed[m] = true;
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c)
      nodes.emplace_back(node->mChildren[c], to_root * node->mChildren[c]->mTransformation);
  }
  for (unsigned m = 0; m < scene->mNumMeshes; ++m)
    if (!placed[m]) add_mesh(scene->mMeshes[m], aiMatrix4x4());  // a mesh no node places: as it is
  if (mesh.triangles.empty()) throw std::runtime_error("mesh file " + path + ": holds no triangles");
  return mesh;
}

}  // namespace vfix::constraints
