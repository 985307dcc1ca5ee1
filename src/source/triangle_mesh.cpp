// Triangle meshes for static geometry: a median-split bounding-volume hierarchy over the
// triangles; the closest point on a triangle is detail/closest_point.h's (shared with the
// bridge's sampling).
#include <chimera/pbd/collider.h>
#include <chimera/pbd/detail/closest_point.h>
#include <chimera/pbd/detail/validate.h>
#include <chimera/pbd/error.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace chimera::pbd {

namespace {

constexpr std::uint32_t kLeafSize = 4;

float squaredDistance(const Aabb& box, const Vec3& p) {
  const Vec3 d = (box.min - p).cwiseMax(p - box.max).cwiseMax(Vec3::Zero());
  return d.squaredNorm();
}

}  // namespace

std::shared_ptr<const TriangleMeshShape> TriangleMeshShape::create(
    std::vector<Vec3> vertices, std::vector<std::array<std::uint32_t, 3>> triangles) {
  if (vertices.empty() || triangles.empty())
    chimera::detail::fail("TriangleMeshShape: needs vertices and triangles, got ", vertices.size(),
                          " vertices and ", triangles.size(), " triangles");
  for (std::size_t i = 0; i < vertices.size(); ++i)
    if (!vertices[i].allFinite())
      chimera::detail::fail("TriangleMeshShape: vertices[", i, "] must be finite, got ",
                            chimera::detail::str(vertices[i]));
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    for (std::uint32_t k : triangles[t])
      if (k >= vertices.size())
        chimera::detail::fail("TriangleMeshShape: triangles[", t, "] uses vertex ", k, " of ",
                              vertices.size());
    const Vec3& a = vertices[triangles[t][0]];
    const Vec3 n = (vertices[triangles[t][1]] - a).cross(vertices[triangles[t][2]] - a);
    if (!(n.norm() > 0.0f))
      chimera::detail::fail("TriangleMeshShape: triangles[", t, "] has no area");
  }
  auto mesh = std::shared_ptr<TriangleMeshShape>(new TriangleMeshShape());
  mesh->vertices_ = std::move(vertices);
  mesh->triangles_ = std::move(triangles);
  const std::uint32_t n = static_cast<std::uint32_t>(mesh->triangles_.size());
  mesh->order_.resize(n);
  std::iota(mesh->order_.begin(), mesh->order_.end(), 0u);
  std::vector<Vec3> centroid(n);
  for (std::uint32_t t = 0; t < n; ++t) {
    const auto& tri = mesh->triangles_[t];
    centroid[t] =
        (mesh->vertices_[tri[0]] + mesh->vertices_[tri[1]] + mesh->vertices_[tri[2]]) / 3.0f;
  }
  // Iterative build: split each range at the median centroid along its longest axis.
  struct Task {
    std::uint32_t node, first, count;
  };
  std::vector<Task> tasks{{0, 0, n}};
  mesh->nodes_.push_back({});
  while (!tasks.empty()) {
    const Task task = tasks.back();
    tasks.pop_back();
    Node& node = mesh->nodes_[task.node];
    node.box = Aabb{};
    Aabb centres;
    for (std::uint32_t k = task.first; k < task.first + task.count; ++k) {
      const auto& tri = mesh->triangles_[mesh->order_[k]];
      for (std::uint32_t v : tri) {
        node.box.min = node.box.min.cwiseMin(mesh->vertices_[v]);
        node.box.max = node.box.max.cwiseMax(mesh->vertices_[v]);
      }
      centres.min = centres.min.cwiseMin(centroid[mesh->order_[k]]);
      centres.max = centres.max.cwiseMax(centroid[mesh->order_[k]]);
    }
    node.first = task.first;
    node.count = task.count;
    if (task.count <= kLeafSize) continue;
    int axis;
    (centres.max - centres.min).maxCoeff(&axis);
    const std::uint32_t mid = task.first + task.count / 2;
    std::nth_element(mesh->order_.begin() + task.first, mesh->order_.begin() + mid,
                     mesh->order_.begin() + task.first + task.count,
                     [&](std::uint32_t a, std::uint32_t b) {
                       return centroid[a][axis] < centroid[b][axis] ||
                              (centroid[a][axis] == centroid[b][axis] && a < b);
                     });
    const std::uint32_t left = static_cast<std::uint32_t>(mesh->nodes_.size());
    mesh->nodes_.push_back({});
    mesh->nodes_.push_back({});
    Node& parent = mesh->nodes_[task.node];  // push_back may have moved it
    parent.count = 0;
    parent.left = left;
    parent.right = left + 1;
    tasks.push_back({left, task.first, mid - task.first});
    tasks.push_back({left + 1, mid, task.first + task.count - mid});
  }
  return mesh;
}

TriangleMeshShape::Hit TriangleMeshShape::closest(const Vec3& p, float maxDistance) const {
  float best = maxDistance * maxDistance;
  Hit hit{std::numeric_limits<float>::infinity(), Vec3::UnitY()};
  std::uint32_t stack[64];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (squaredDistance(node.box, p) > best) continue;
    if (node.count == 0) {
      if (top + 2 > 64) continue;  // depth is ~log2(n): never reached for any real mesh
      stack[top++] = node.right;
      stack[top++] = node.left;
      continue;
    }
    for (std::uint32_t k = node.first; k < node.first + node.count; ++k) {
      const auto& tri = triangles_[order_[k]];
      const Vec3 &a = vertices_[tri[0]], &b = vertices_[tri[1]], &c = vertices_[tri[2]];
      const Vec3 q = detail::closestOnTriangle(p, a, b, c);
      const float d2 = (p - q).squaredNorm();
      if (d2 > best) continue;
      best = d2;
      const Vec3 face = (b - a).cross(c - a).normalized();
      const float d = std::sqrt(d2);
      const float side = face.dot(p - q) < 0.0f ? -1.0f : 1.0f;
      hit.distance = side * d;
      hit.normal = d > 1e-7f ? Vec3(side * (p - q) / d) : face;
    }
  }
  return hit;
}

Aabb TriangleMeshShape::bounds() const {
  return nodes_.front().box;
}

}  // namespace chimera::pbd
