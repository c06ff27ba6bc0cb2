// Scene::LoadMesh: model files through assimp (kept in its own translation unit so assimp stays a
// private dependency).
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "voxtrav/sim/scene.hpp"

namespace voxtrav::sim {

Status Scene::LoadMesh(const std::string& path, const Eigen::Isometry3d& T_world_mesh,
                       ObjectId* id, double scale) {
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    return Status::Error(StatusCode::kInvalidArgument, "load mesh {}: scale must be > 0, got {}",
                         path, scale);
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return Status::Error(StatusCode::kNotFound, "load mesh {}: no such file", path);
  }
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(
      path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_PreTransformVertices |
                aiProcess_SortByPType | aiProcess_FindDegenerates);
  if (scene == nullptr || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) != 0) {
    return Status::Error(StatusCode::kCorrupt, "load mesh {}: assimp could not parse it: {}", path,
                         importer.GetErrorString());
  }
  // Text formats such as OBJ "parse" arbitrary text into a scene without meshes: nothing in the
  // file was recognised as geometry, so it is reported as corrupt rather than as empty.
  if (scene->mNumMeshes == 0) {
    return Status::Error(StatusCode::kCorrupt, "load mesh {}: assimp found no geometry in it",
                         path);
  }
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    const auto base = static_cast<std::uint32_t>(vertices.size());
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D& p = mesh->mVertices[v];
      vertices.emplace_back(scale * p.x, scale * p.y, scale * p.z);
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines
      triangles.push_back({base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]});
    }
  }
  if (triangles.empty()) {
    return Status::Error(StatusCode::kInvalidArgument, "load mesh {}: the file has no triangles",
                         path);
  }
  const Status s = AddTriangleMesh(T_world_mesh, vertices, triangles, id);
  return s.ok() ? s : s.WithContext(path);
}

}  // namespace voxtrav::sim
