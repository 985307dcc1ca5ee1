// Validation of user input: groups and colliders, checked before anything changes.
#include <algorithm>
#include <cmath>
#include <string>

#include "world_state.h"

namespace chimera::pbd {

using detail::finite;
using detail::requireFinite;
using detail::requireNonNegative;
using detail::requirePositive;

void ParticleWorld::Impl::validateCollider(const Collider& c) const {
  requireFinite("collider.pose.position", c.pose.position);
  if (!c.pose.orientation.coeffs().allFinite() || c.pose.orientation.norm() < 1e-6f)
    fail("collider.pose.orientation must be a finite non-zero quaternion, got ",
         detail::str(c.pose.orientation.vec()), " w ", c.pose.orientation.w());
  requireNonNegative("collider.material.staticFriction", c.material.staticFriction);
  requireNonNegative("collider.material.kineticFriction", c.material.kineticFriction);
  if (!(c.material.restitution >= 0.0f && c.material.restitution <= 1.0f))
    fail("collider.material.restitution must be in [0, 1], got ", c.material.restitution);
  switch (c.type) {
    case ColliderType::Plane:
      requireFinite("collider.normal", c.normal);
      if (c.normal.norm() < 1e-6f)
        fail("collider.normal must be non-zero, got ", detail::str(c.normal));
      requireFinite("collider.offset", c.offset);
      break;
    case ColliderType::Box:
      for (int k = 0; k < 3; ++k) requirePositive("collider.halfExtents", c.halfExtents[k]);
      break;
    case ColliderType::Sphere:
      requirePositive("collider.radius", c.radius);
      break;
    case ColliderType::Capsule:
      requirePositive("collider.radius", c.radius);
      requireNonNegative("collider.halfHeight", c.halfHeight);
      break;
    case ColliderType::Cylinder:
    case ColliderType::Cone:
      requirePositive("collider.radius", c.radius);
      requirePositive("collider.halfHeight", c.halfHeight);
      break;
    case ColliderType::TriangleMesh:
      if (!c.mesh) fail("collider.mesh must be set for a triangle mesh");
      break;
    case ColliderType::ConvexHull:
      if (c.planes.size() < 4)
        fail("collider.planes: a convex hull needs at least 4 planes, got ", c.planes.size());
      for (std::size_t k = 0; k < c.planes.size(); ++k) {
        if (!c.planes[k].allFinite() || c.planes[k].head<3>().norm() < 1e-6f)
          fail("collider.planes[", k, "] must be finite with a non-zero normal");
      }
      break;
  }
}

// Field names ("GroupDef.particles[7].mass") are built only when a check fails: a switch to
// particles validates a whole cluster, and building a name per particle and member was most of
// the cost of a switch (issue 13). Each block tests the plain conditions and, when one fails,
// calls the named helpers, which throw the same message the eager version gave.
void ParticleWorld::Impl::validateGroup(const GroupDef& def) const {
  const std::size_t n = def.particles.size();
  if (n == 0) fail("GroupDef.particles must not be empty");
  auto positive = [](float f) { return std::isfinite(f) && f > 0.0f; };
  auto nonNegative = [](float f) { return std::isfinite(f) && f >= 0.0f; };
  for (std::size_t i = 0; i < n; ++i) {
    const ParticleDef& p = def.particles[i];
    if (finite(p.position) && finite(p.velocity) && positive(p.mass) && positive(p.radius))
      continue;
    const std::string f = "GroupDef.particles[" + std::to_string(i) + "]";
    requireFinite(f + ".position", p.position);
    requireFinite(f + ".velocity", p.velocity);
    requirePositive(f + ".mass", p.mass);
    requirePositive(f + ".radius", p.radius);
  }
  requireNonNegative("GroupDef.material.staticFriction", def.material.staticFriction);
  requireNonNegative("GroupDef.material.kineticFriction", def.material.kineticFriction);
  if (!(def.material.restitution >= 0.0f && def.material.restitution <= 1.0f))
    fail("GroupDef.material.restitution must be in [0, 1], got ", def.material.restitution);
  // `name` builds the field's name, called only when the index is out of range.
  auto index = [n](auto&& name, std::uint32_t i) {
    if (i >= n) fail(name(), " = ", i, " is out of range (the group has ", n, " particles)");
  };
  auto item = [](const char* kind, std::size_t k) {
    return std::string("GroupDef.") + kind + "[" + std::to_string(k) + "]";
  };
  for (std::size_t k = 0; k < def.distances.size(); ++k) {
    const DistanceDef& d = def.distances[k];
    auto f = [&] { return item("distances", k); };
    index([&] { return f() + ".a"; }, d.a);
    index([&] { return f() + ".b"; }, d.b);
    if (d.a == d.b) fail(f(), " joins particle ", d.a, " to itself");
    const float len = (def.particles[d.a].position - def.particles[d.b].position).norm();
    if (d.restLength < 0.0f && !(len > 0.0f))
      fail(f(), " joins coincident particles ", d.a, " and ", d.b,
           " and takes its rest length from them");
    if (!finite(d.restLength)) requireFinite(f() + ".restLength", d.restLength);
    if (!nonNegative(d.compliance)) requireNonNegative(f() + ".compliance", d.compliance);
    if (!(d.breakForce > 0.0f))
      fail(f(), ".breakForce must be > 0 (or infinity), got ", d.breakForce);
    if (!(d.breakStrain > 0.0f))
      fail(f(), ".breakStrain must be > 0 (or infinity), got ", d.breakStrain);
    if (d.restLength >= 0.0f && d.restLength == 0.0f && std::isfinite(d.breakStrain))
      fail(f(), ".breakStrain needs a rest length > 0, got restLength 0");
  }
  for (std::size_t k = 0; k < def.shapeMatches.size(); ++k) {
    const ShapeMatchDef& s = def.shapeMatches[k];
    auto f = [&] { return item("shapeMatches", k); };
    if (!(s.stiffness > 0.0f && s.stiffness <= 1.0f))
      fail(f(), ".stiffness must be in (0, 1], got ", s.stiffness);
    const std::size_t count = s.particles.empty() ? n : s.particles.size();
    auto member = [&](std::size_t j) {
      return s.particles.empty() ? static_cast<std::uint32_t>(j) : s.particles[j];
    };
    if (count < 2) fail(f(), " needs at least 2 particles, got ", count);
    if (!s.particles.empty()) {
      for (std::size_t j = 0; j < count; ++j)
        index([&] { return f() + ".particles[" + std::to_string(j) + "]"; }, member(j));
      std::vector<std::uint32_t> sorted = s.particles;
      std::sort(sorted.begin(), sorted.end());
      if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
        fail(f(), ".particles lists a particle twice");
    }
    const Vec3 p0 = def.particles[member(0)].position;
    bool spread = false;
    for (std::size_t j = 0; j < count && !spread; ++j)
      spread = def.particles[member(j)].position != p0;
    if (!spread) fail(f(), " has all its particles coincident: no rest shape to match");
  }
  for (std::size_t k = 0; k < def.volumes.size(); ++k) {
    const VolumeDef& vd = def.volumes[k];
    auto f = [&] { return item("volumes", k); };
    for (int j = 0; j < 4; ++j)
      index([&] { return f() + ".p[" + std::to_string(j) + "]"; }, vd.p[j]);
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b)
        if (vd.p[a] == vd.p[b]) fail(f(), " uses particle ", vd.p[a], " twice");
    if (std::isnan(vd.restVolume)) {
      const float vol =
          tetraVolume(def.particles[vd.p[0]].position, def.particles[vd.p[1]].position,
                      def.particles[vd.p[2]].position, def.particles[vd.p[3]].position);
      if (!(std::fabs(vol) > 0.0f)) fail(f(), " is a degenerate (flat) tetrahedron: volume ", vol);
    } else if (!finite(vd.restVolume)) {
      requireFinite(f() + ".restVolume", vd.restVolume);
    }
    if (!nonNegative(vd.compliance)) requireNonNegative(f() + ".compliance", vd.compliance);
  }
  for (std::size_t k = 0; k < def.attachments.size(); ++k) {
    const AttachmentDef& a = def.attachments[k];
    auto f = [&] { return item("attachments", k); };
    index([&] { return f() + ".particle"; }, a.particle);
    if (!finite(a.target)) requireFinite(f() + ".target", a.target);
    if (!nonNegative(a.compliance)) requireNonNegative(f() + ".compliance", a.compliance);
  }
  for (std::size_t k = 0; k < def.generals.size(); ++k) {
    const GeneralDef& gd = def.generals[k];
    auto f = [&] { return item("generals", k); };
    if (gd.particles.empty()) fail(f(), ".particles must not be empty");
    for (std::size_t j = 0; j < gd.particles.size(); ++j)
      index([&] { return f() + ".particles[" + std::to_string(j) + "]"; }, gd.particles[j]);
    if (!gd.evaluate) fail(f(), ".evaluate must be set");
    if (!nonNegative(gd.compliance)) requireNonNegative(f() + ".compliance", gd.compliance);
  }
}

}  // namespace chimera::pbd
