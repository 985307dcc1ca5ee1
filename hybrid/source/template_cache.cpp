// The cluster template cache: one template per shape, mass properties and cluster settings.
#include "world_impl.h"

namespace chimera {

using detail::particleMaterial;

namespace {

// Serialisation of everything a cluster template depends on: the key of the template cache.
struct KeyWriter {
  std::string bytes;
  template <class T>
  void raw(const T& v) {
    bytes.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void vec(const Vec3& v) {
    raw(v.x());
    raw(v.y());
    raw(v.z());
  }
  void shape(const bridge::ShapeDesc& s) {
    raw(s.type);
    vec(s.halfExtents);
    raw(s.radius);
    raw(s.halfHeight);
    raw(s.axis);
    raw(s.margin);
    raw(s.points.size());
    for (const Vec3& p : s.points) vec(p);
    raw(s.triangles.size());
    for (const auto& t : s.triangles) raw(t);
    raw(s.children.size());
    for (const bridge::ShapeChild& c : s.children) {
      vec(c.pose.position);
      raw(c.pose.orientation.coeffs().x());
      raw(c.pose.orientation.coeffs().y());
      raw(c.pose.orientation.coeffs().z());
      raw(c.pose.orientation.coeffs().w());
      shape(c.shape);
    }
  }
  void settings(const bridge::ClusterSettings& c) {
    raw(c.particleRadius);
    raw(c.model);
    raw(c.shapeMatchStiffness);
    raw(c.diagonalLinks);
    raw(c.linkCompliance);
    raw(c.breakable);
    raw(c.breakForce);
    raw(c.breakStrain);
    raw(c.maxParticles);
    raw(c.minFragmentParticles);
    raw(c.smallFragments);
    raw(c.debrisLifetime);
    raw(c.preFracture.seeds.size());
    for (const Vec3& p : c.preFracture.seeds) vec(p);
    raw(c.preFracture.pieces);
    raw(c.preFracture.weakening);
    raw(c.material.staticFriction);
    raw(c.material.kineticFriction);
    raw(c.material.restitution);
  }
};

}  // namespace

std::shared_ptr<const bridge::ClusterTemplate> HybridWorld::Impl::clusterFor(const BodyDef& def,
                                                                             const Vec3& inertia) {
  bridge::ClusterSettings cs = def.cluster;
  cs.material = particleMaterial(def.material);
  KeyWriter key;
  key.shape(def.shape);
  key.raw(def.mass);
  key.vec(inertia);
  key.settings(cs);
  auto it = templates.find(key.bytes);
  if (it != templates.end()) return it->second;
  auto t = bridge::buildClusterTemplate(def.shape, {def.mass, inertia}, cs);
  templates.emplace(std::move(key.bytes), t);
  return t;
}

}  // namespace chimera
