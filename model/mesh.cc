#include "model/mesh.h"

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

double Mesh::BoundingBoxDiagonal() const { return skinfit::BoundingBoxDiagonal(positions); }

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
