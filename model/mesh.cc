#include "model/mesh.h"

#include <algorithm>
#include <sstream>

namespace skinfit {

double BoundingBoxDiagonal(const Eigen::Matrix3Xd& points) {
  if (points.cols() == 0) return 0.0;
  return (points.rowwise().maxCoeff() - points.rowwise().minCoeff()).norm();
}

double MeanSquaredRadius(const Eigen::Matrix3Xd& points) {
  if (points.cols() == 0) return 0;
  const Eigen::Vector3d centroid = points.rowwise().mean();
  return (points.colwise() - centroid).squaredNorm() / static_cast<double>(points.cols());
}

Status CheckRestMesh(const Mesh& mesh) {
  const int v_count = mesh.vertex_count();
  if (v_count == 0) return Status::BadInput("the mesh has no vertices");
  Status s = mesh.Validate();
  if (!s.ok()) return s;
  Eigen::Index at = 0;
  const double largest = mesh.positions.cwiseAbs().colwise().maxCoeff().maxCoeff(&at);
  auto point = [&](int v) {
    std::ostringstream o;
    o << "(" << mesh.positions(0, v) << ", " << mesh.positions(1, v) << ", " << mesh.positions(2, v) << ")";
    return o.str();
  };
  if (largest > 1e12) {
    return Status::BadInput("vertex " + std::to_string(at) + " is at " + point(static_cast<int>(at)) +
                            ": coordinates beyond 1e12 lose the precision a fit needs; export the mesh in other units");
  }
  // stableNorm: an extent of 1e-300 squares to 0 in a plain norm.
  const double diagonal = (mesh.positions.rowwise().maxCoeff() - mesh.positions.rowwise().minCoeff()).stableNorm();
  if (diagonal == 0) {
    return Status::BadInput(v_count == 1 ? "the mesh is one vertex, at " + point(0) + ": it needs an extent"
                                         : "all " + std::to_string(v_count) + " vertices are at one point, " +
                                               point(0) + ": the mesh needs an extent");
  }
  if (diagonal < 1e-9) {
    std::ostringstream o;
    o << "the mesh spans " << diagonal << " (its bounding-box diagonal), below 1e-9: export it in other units";
    return Status::BadInput(o.str());
  }
  return Status::Ok();
}

double Mesh::BoundingBoxDiagonal() const { return skinfit::BoundingBoxDiagonal(positions); }

int Mesh::source_count() const {
  int n = 0;
  for (int s : source_vertex) n = std::max(n, s + 1);
  return n;
}

bool Mesh::source_is_identity() const {
  for (size_t v = 0; v < source_vertex.size(); ++v)
    if (source_vertex[v] != static_cast<int>(v)) return false;
  return true;
}

Status Mesh::Validate() const {
  const int v_count = vertex_count();
  for (int v = 0; v < v_count; ++v) {
    if (!positions.col(v).allFinite()) {
      return Status::BadInput("vertex " + std::to_string(v) + " has a non-finite position");
    }
  }
  if (normals.cols() != 0 && normals.cols() != v_count) {
    return Status::BadInput("normal count " + std::to_string(normals.cols()) + " differs from vertex count " +
                            std::to_string(v_count));
  }
  for (int t = 0; t < triangles.cols(); ++t) {
    for (int c = 0; c < 3; ++c) {
      const int i = triangles(c, t);
      if (i < 0 || i >= v_count) {
        return Status::BadInput("triangle " + std::to_string(t) + " refers to vertex " + std::to_string(i) + " of " +
                                std::to_string(v_count));
      }
    }
  }
  if (!source_vertex.empty() && static_cast<int>(source_vertex.size()) != v_count) {
    return Status::BadInput("source vertices (" + std::to_string(source_vertex.size()) + ") differ from vertex count " +
                            std::to_string(v_count));
  }
  for (size_t v = 0; v < source_vertex.size(); ++v) {
    if (source_vertex[v] < 0) return Status::BadInput("vertex " + std::to_string(v) + " has a negative source vertex");
  }
  if (!parts.empty()) {
    int next = 0;
    for (const MeshPart& p : parts) {
      if (p.first_vertex != next || p.vertex_count < 0) {
        return Status::BadInput("mesh part '" + p.name + "' does not follow the previous part");
      }
      next += p.vertex_count;
    }
    if (next != v_count) {
      return Status::BadInput("mesh parts cover " + std::to_string(next) + " of " + std::to_string(v_count) +
                              " vertices");
    }
  }
  return Status::Ok();
}

}  // namespace skinfit
