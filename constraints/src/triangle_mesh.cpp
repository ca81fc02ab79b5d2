#include "vfix/constraints/triangle_mesh.hpp"

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Importer.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <map>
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

TriangleMesh load_triangle_mesh(const std::string& path, double scale) {
  if (!std::filesystem::exists(path)) throw std::runtime_error("mesh file " + path + ": no such file");
  if (!std::isfinite(scale) || scale <= 0.0) throw std::runtime_error("mesh file " + path + ": scale must be > 0");
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                                     aiProcess_PreTransformVertices | aiProcess_SortByPType);
  if (scene == nullptr) {
    throw std::runtime_error("mesh file " + path + ": cannot read it (" + importer.GetErrorString() + ")");
  }
  // assimp's JoinIdenticalVertices keeps apart corners that differ in their normal (STL has one
  // per face), so vertices are welded here by exact position: a closed surface stays closed.
  TriangleMesh mesh;
  std::map<std::array<float, 3>, int> index_of;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* in = scene->mMeshes[m];
    std::vector<int> welded(in->mNumVertices);
    for (unsigned v = 0; v < in->mNumVertices; ++v) {
      const aiVector3D& p = in->mVertices[v];
      auto [it, fresh] = index_of.try_emplace({p.x, p.y, p.z}, static_cast<int>(mesh.vertices_m.size()));
      if (fresh) mesh.vertices_m.emplace_back(scale * p.x, scale * p.y, scale * p.z);
      welded[v] = it->second;
    }
    for (unsigned f = 0; f < in->mNumFaces; ++f) {
      const aiFace& face = in->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines carry no surface
      mesh.triangles.emplace_back(welded[face.mIndices[0]], welded[face.mIndices[1]], welded[face.mIndices[2]]);
    }
  }
  if (mesh.triangles.empty()) throw std::runtime_error("mesh file " + path + ": holds no triangles");
  return mesh;
}

}  // namespace vfix::constraints
