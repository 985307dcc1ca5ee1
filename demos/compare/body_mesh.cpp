#include "body_mesh.h"

#include <LinearMath/btConvexHullComputer.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace chimera::compare {
namespace {

using Tri = std::array<std::uint32_t, 3>;

// Maps a lathe's local frame (radial x, z; height y) onto the shape axis.
Vec3 onAxis(const Vec3& p, int axis) {
  if (axis == 0) return Vec3(p.y(), p.z(), p.x());
  if (axis == 2) return Vec3(p.z(), p.x(), p.y());
  return p;
}

// Surface of revolution of a profile (radius, height), listed from the bottom up, about `axis`.
void lathe(const std::vector<std::pair<float, float>>& profile, int axis, TriangleMesh& m,
           int slices = 20) {
  const float pi = std::numbers::pi_v<float>;
  const auto base = std::uint32_t(m.vertices.size());
  for (const auto& [r, y] : profile)
    for (int i = 0; i < slices; ++i) {
      const float a = 2.0f * pi * float(i) / float(slices);
      m.vertices.push_back(onAxis(Vec3(r * std::cos(a), y, r * std::sin(a)), axis));
    }
  const auto at = [&](std::size_t j, int i) {
    return base + std::uint32_t(j * std::size_t(slices) + std::size_t(i % slices));
  };
  for (std::size_t j = 0; j + 1 < profile.size(); ++j)
    for (int i = 0; i < slices; ++i) {
      // (a_i, b_i, a_i+1) and (a_i+1, b_i, b_i+1) face outwards for a profile going up.
      if (profile[j].first > 0) m.triangles.push_back({at(j, i), at(j + 1, i), at(j, i + 1)});
      if (profile[j + 1].first > 0)
        m.triangles.push_back({at(j, i + 1), at(j + 1, i), at(j + 1, i + 1)});
    }
}

// Half sphere profile of radius r about height y0, from the pole (-1: bottom, +1: top) or to it.
void hemisphere(std::vector<std::pair<float, float>>& p, float r, float y0, bool top,
                int stacks = 6) {
  const float h = 0.5f * std::numbers::pi_v<float>;
  for (int k = 0; k <= stacks; ++k) {
    const float t = top ? h * float(k) / float(stacks) : -h + h * float(k) / float(stacks);
    p.push_back({r * std::cos(t), y0 + r * std::sin(t)});
  }
}

void box(const Vec3& half, TriangleMesh& m, int n = 4) {
  for (int axis = 0; axis < 3; ++axis)
    for (float s : {-1.0f, 1.0f}) {
      Vec3 nrm = Vec3::Zero();
      nrm[axis] = s;
      const Vec3 u = Vec3::Unit((axis + 1) % 3), w = Vec3::Unit((axis + 2) % 3);
      const auto base = std::uint32_t(m.vertices.size());
      for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
          const Vec3 p = nrm + u * (-1.0f + 2.0f * float(i) / float(n)) +
                         w * (-1.0f + 2.0f * float(j) / float(n));
          m.vertices.push_back(p.cwiseProduct(half));
        }
      const auto at = [&](int i, int j) { return base + std::uint32_t(j * (n + 1) + i); };
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          // u x w = +normal: counter-clockwise for s > 0, flipped for s < 0.
          if (s > 0) {
            m.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
            m.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
          } else {
            m.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i + 1, j)});
            m.triangles.push_back({at(i, j), at(i, j + 1), at(i + 1, j + 1)});
          }
        }
    }
}

// The convex hull of `points` grown by `margin`, flat faces fanned into triangles facing out.
// The growth is the Minkowski sum with the 26 directions of a cube's corners, edges and faces
// at distance `margin` (a polytope inside the sphere of that radius, so the drawn surface lies
// between the hull and its true margin, at most margin (1 - cos 27.4 deg) = 0.11 margin inside).
// The hull is Bullet's btConvexHullComputer; a flat or degenerate set gives no faces.
void hull(const std::vector<Vec3>& points, float margin, TriangleMesh& m) {
  std::vector<btVector3> cloud;
  std::vector<Vec3> directions;
  if (margin > 0.0f)
    for (int i = -1; i <= 1; ++i)
      for (int j = -1; j <= 1; ++j)
        for (int k = -1; k <= 1; ++k)
          if (i != 0 || j != 0 || k != 0)
            directions.push_back(Vec3(float(i), float(j), float(k)).normalized() * margin);
  if (directions.empty()) directions.push_back(Vec3::Zero());
  for (const Vec3& p : points)
    for (const Vec3& d : directions)
      cloud.emplace_back(p.x() + d.x(), p.y() + d.y(), p.z() + d.z());
  if (cloud.size() < 4) return;
  btConvexHullComputer hc;
  if (hc.compute(&cloud[0].x(), sizeof(btVector3), int(cloud.size()), 0.0f, 0.0f) < 0.0f) return;
  Vec3 centre = Vec3::Zero();
  for (int i = 0; i < hc.vertices.size(); ++i)
    centre += Vec3(hc.vertices[i].x(), hc.vertices[i].y(), hc.vertices[i].z());
  centre /= float(std::max(1, hc.vertices.size()));
  const auto base = std::uint32_t(m.vertices.size());
  for (int i = 0; i < hc.vertices.size(); ++i)
    m.vertices.emplace_back(hc.vertices[i].x(), hc.vertices[i].y(), hc.vertices[i].z());
  for (int f = 0; f < hc.faces.size(); ++f) {
    const btConvexHullComputer::Edge* first = &hc.edges[hc.faces[f]];
    const std::uint32_t a = base + std::uint32_t(first->getSourceVertex());
    for (const btConvexHullComputer::Edge* e = first->getNextEdgeOfFace();
         e->getTargetVertex() != first->getSourceVertex(); e = e->getNextEdgeOfFace()) {
      Tri t = {a, base + std::uint32_t(e->getSourceVertex()),
               base + std::uint32_t(e->getTargetVertex())};
      const Vec3 &p0 = m.vertices[t[0]], &p1 = m.vertices[t[1]], &p2 = m.vertices[t[2]];
      if ((p1 - p0).cross(p2 - p0).dot(p0 - centre) < 0.0f) std::swap(t[1], t[2]);
      m.triangles.push_back(t);
    }
  }
}

void append(const bridge::ShapeDesc& s, const Pose& pose, TriangleMesh& m) {
  using bridge::ShapeType;
  const auto first = m.vertices.size();
  std::vector<std::pair<float, float>> profile;
  switch (s.type) {
    case ShapeType::Box:
      box(s.halfExtents, m);
      break;
    case ShapeType::Sphere:
      hemisphere(profile, s.radius, 0.0f, false, 6);
      profile.pop_back();
      hemisphere(profile, s.radius, 0.0f, true, 6);
      lathe(profile, 1, m);
      break;
    case ShapeType::Capsule:
      hemisphere(profile, s.radius, -s.halfHeight, false);
      hemisphere(profile, s.radius, s.halfHeight, true);
      lathe(profile, s.axis, m);
      break;
    case ShapeType::Cylinder:
      profile = {{0.0f, -s.halfHeight}, {s.radius, -s.halfHeight}};
      for (int k = 1; k <= 4; ++k)
        profile.push_back({s.radius, -s.halfHeight + 2.0f * s.halfHeight * float(k) / 4.0f});
      profile.push_back({0.0f, s.halfHeight});
      lathe(profile, s.axis, m);
      break;
    case ShapeType::Cone:
      profile = {{0.0f, -s.halfHeight}};
      for (int k = 0; k <= 4; ++k)
        profile.push_back({s.radius * (1.0f - float(k) / 4.0f),
                           -s.halfHeight + 2.0f * s.halfHeight * float(k) / 4.0f});
      lathe(profile, s.axis, m);
      break;
    case ShapeType::TriangleMesh: {
      const auto base = std::uint32_t(m.vertices.size());
      m.vertices.insert(m.vertices.end(), s.points.begin(), s.points.end());
      for (const Tri& t : s.triangles)
        m.triangles.push_back({base + t[0], base + t[1], base + t[2]});
      break;
    }
    case ShapeType::ConvexHull:
      hull(s.points, s.margin, m);
      break;
    case ShapeType::Compound:
      if (isFlatFragment(s)) {
        std::vector<Vec3> centres;
        for (const bridge::ShapeChild& child : s.children) centres.push_back(child.pose.position);
        hull(centres, s.children.front().shape.radius, m);
        break;
      }
      for (const bridge::ShapeChild& child : s.children) {
        Pose p;
        p.position = pose.position + pose.orientation * child.pose.position;
        p.orientation = pose.orientation * child.pose.orientation;
        append(child.shape, p, m);
      }
      return;
  }
  for (std::size_t i = first; i < m.vertices.size(); ++i)
    m.vertices[i] = pose.position + pose.orientation * m.vertices[i];
}

}  // namespace

bool isFlatFragment(const bridge::ShapeDesc& s) {
  if (s.type != bridge::ShapeType::Compound || s.children.size() < 2) return false;
  for (const bridge::ShapeChild& c : s.children)
    if (c.shape.type != bridge::ShapeType::Sphere ||
        c.shape.radius != s.children.front().shape.radius ||
        c.pose.orientation.coeffs() != Quat::Identity().coeffs())
      return false;
  return true;
}

TriangleMesh shapeMesh(const bridge::ShapeDesc& s) {
  TriangleMesh m;
  append(s, Pose{}, m);
  return m;
}

TriangleMesh posed(const TriangleMesh& m, const Pose& pose) {
  TriangleMesh out = m;
  for (Vec3& v : out.vertices) v = pose.position + pose.orientation * v;
  return out;
}

std::uint32_t brokenLinkCount(const HybridWorld& w, BodyId id) {
  const pbd::GroupHandle g = w.particleGroup(id);
  if (!g.isSet()) return 0;
  const std::shared_ptr<const bridge::ClusterTemplate> t = w.clusterTemplate(id);
  // The group's distance constraints are the template's links, in order (rigidToCluster).
  std::uint32_t n = 0;
  for (std::uint32_t l = 0; t && l < t->links.size(); ++l)
    n += w.particleWorld().isBroken(g, l) ? 1 : 0;
  return n;
}

const TriangleMesh* ClusterSkins::skin(const HybridWorld& w, BodyId id) {
  if (w.representation(id) != Representation::Particles) return nullptr;
  std::shared_ptr<const bridge::ClusterTemplate> t = w.clusterTemplate(id);
  if (!t) return nullptr;
  auto it = entries_.find(t.get());
  if (it == entries_.end()) {
    Entry e;
    e.cluster = t;
    e.rest = shapeMesh(t->shape);
    if (!e.rest.empty()) e.binding = bridge::bindSkin(*t, e.rest.vertices);
    it = entries_.emplace(t.get(), std::move(e)).first;
  }
  const Entry& e = it->second;
  if (e.rest.empty()) return nullptr;
  const std::span<const Vec3> x = w.particlePositions(id);
  if (x.size() != t->size()) return nullptr;  // particles lost (quarantine): no mesh
  out_.vertices.resize(e.rest.vertices.size());

  // Broken links (the group's distance constraints are the template's links, in order).
  const pbd::GroupHandle g = w.particleGroup(id);
  broken_.clear();
  for (std::uint32_t l = 0; l < t->links.size(); ++l)
    if (w.particleWorld().isBroken(g, l)) broken_.push_back(l);
  if (broken_.empty()) {
    out_.triangles = e.rest.triangles;
    cutCount_ = out_.triangles.size();
    bridge::skinVertices(e.binding, x, w.transform(id).orientation, out_.vertices);
    return &out_;
  }
  auto c = std::find_if(cut_.begin(), cut_.end(), [&](const Cut& k) { return k.body == id; });
  if (c == cut_.end()) c = cut_.insert(cut_.end(), Cut{});
  if (!(c->group == g) || c->broken != broken_ || c->binding.offsets.empty()) {
    c->body = id;
    c->group = g;
    c->broken = broken_;
    c->components = bridge::linkComponents(*t, broken_);
    c->binding = bridge::bindSkinCut(*t, e.rest.vertices, broken_);
    c->triangles = bridge::cutTriangles(*t, c->binding, broken_, e.rest.triangles);
  }
  c->used = true;
  // Single-particle fragments have no rotation of their own: they keep the body's.
  c->rotations.assign(
      std::size_t(*std::max_element(c->components.begin(), c->components.end())) + 1,
      w.transform(id).orientation);
  bridge::componentRotations(*t, c->components, x, c->rotations);
  bridge::skinVerticesCut(*t, c->binding, x, c->rotations, out_.vertices);
  // Pieces hanging on a few unbroken links swing apart, and their skins (each vertex turning
  // with its own few particles) open there: a triangle stretched past kMaxStretch x its rest
  // edge is hidden rather than drawn as a sheet across the opening.
  cutCount_ = c->triangles.size();
  out_.triangles.clear();
  for (const auto& tri : c->triangles) {
    bool keep = true;
    for (int k = 0; k < 3 && keep; ++k) {
      const std::uint32_t a = tri[k], b = tri[(k + 1) % 3];
      const float rest = (e.rest.vertices[a] - e.rest.vertices[b]).norm();
      keep = (out_.vertices[a] - out_.vertices[b]).norm() <= kMaxStretch * rest;
    }
    if (keep) out_.triangles.push_back(tri);
  }
  return &out_;
}

void ClusterSkins::prune() {
  std::erase_if(entries_, [](const auto& kv) { return kv.second.cluster.use_count() == 1; });
  std::erase_if(cut_, [](const Cut& c) { return !c.used; });
  for (Cut& c : cut_) c.used = false;
}

}  // namespace chimera::compare
