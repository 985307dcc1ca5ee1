// Validation of user input: groups and colliders, checked before anything changes.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "world_state.h"

namespace chimera::pbd {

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

void ParticleWorld::Impl::validateGroup(const GroupDef& def) const {
  const std::size_t n = def.particles.size();
  if (n == 0) fail("GroupDef.particles must not be empty");
  for (std::size_t i = 0; i < n; ++i) {
    const ParticleDef& p = def.particles[i];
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
  auto index = [n](const std::string& f, std::uint32_t i) {
    if (i >= n) fail(f, " = ", i, " is out of range (the group has ", n, " particles)");
  };
  for (std::size_t k = 0; k < def.distances.size(); ++k) {
    const DistanceDef& d = def.distances[k];
    const std::string f = "GroupDef.distances[" + std::to_string(k) + "]";
    index(f + ".a", d.a);
    index(f + ".b", d.b);
    if (d.a == d.b) fail(f, " joins particle ", d.a, " to itself");
    const float len = (def.particles[d.a].position - def.particles[d.b].position).norm();
    if (d.restLength < 0.0f && !(len > 0.0f))
      fail(f, " joins coincident particles ", d.a, " and ", d.b,
           " and takes its rest length from them");
    requireFinite(f + ".restLength", d.restLength);
    requireNonNegative(f + ".compliance", d.compliance);
    if (!(d.breakForce > 0.0f))
      fail(f, ".breakForce must be > 0 (or infinity), got ", d.breakForce);
    if (!(d.breakStrain > 0.0f))
      fail(f, ".breakStrain must be > 0 (or infinity), got ", d.breakStrain);
    if (d.restLength >= 0.0f && d.restLength == 0.0f && std::isfinite(d.breakStrain))
      fail(f, ".breakStrain needs a rest length > 0, got restLength 0");
  }
  for (std::size_t k = 0; k < def.shapeMatches.size(); ++k) {
    const ShapeMatchDef& s = def.shapeMatches[k];
    const std::string f = "GroupDef.shapeMatches[" + std::to_string(k) + "]";
    if (!(s.stiffness > 0.0f && s.stiffness <= 1.0f))
      fail(f, ".stiffness must be in (0, 1], got ", s.stiffness);
    std::vector<std::uint32_t> members = s.particles;
    if (members.empty()) {
      members.resize(n);
      std::iota(members.begin(), members.end(), 0u);
    }
    if (members.size() < 2) fail(f, " needs at least 2 particles, got ", members.size());
    for (std::size_t j = 0; j < members.size(); ++j)
      index(f + ".particles[" + std::to_string(j) + "]", members[j]);
    std::vector<std::uint32_t> sorted = members;
    std::sort(sorted.begin(), sorted.end());
    if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
      fail(f, ".particles lists a particle twice");
    const Vec3 p0 = def.particles[members[0]].position;
    bool spread = false;
    for (std::uint32_t m : members) spread = spread || def.particles[m].position != p0;
    if (!spread) fail(f, " has all its particles coincident: no rest shape to match");
  }
  for (std::size_t k = 0; k < def.volumes.size(); ++k) {
    const VolumeDef& vd = def.volumes[k];
    const std::string f = "GroupDef.volumes[" + std::to_string(k) + "]";
    for (int j = 0; j < 4; ++j) index(f + ".p[" + std::to_string(j) + "]", vd.p[j]);
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b)
        if (vd.p[a] == vd.p[b]) fail(f, " uses particle ", vd.p[a], " twice");
    if (std::isnan(vd.restVolume)) {
      const float vol =
          tetraVolume(def.particles[vd.p[0]].position, def.particles[vd.p[1]].position,
                      def.particles[vd.p[2]].position, def.particles[vd.p[3]].position);
      if (!(std::fabs(vol) > 0.0f)) fail(f, " is a degenerate (flat) tetrahedron: volume ", vol);
    } else {
      requireFinite(f + ".restVolume", vd.restVolume);
    }
    requireNonNegative(f + ".compliance", vd.compliance);
  }
  for (std::size_t k = 0; k < def.attachments.size(); ++k) {
    const AttachmentDef& a = def.attachments[k];
    const std::string f = "GroupDef.attachments[" + std::to_string(k) + "]";
    index(f + ".particle", a.particle);
    requireFinite(f + ".target", a.target);
    requireNonNegative(f + ".compliance", a.compliance);
  }
  for (std::size_t k = 0; k < def.generals.size(); ++k) {
    const GeneralDef& gd = def.generals[k];
    const std::string f = "GroupDef.generals[" + std::to_string(k) + "]";
    if (gd.particles.empty()) fail(f, ".particles must not be empty");
    for (std::size_t j = 0; j < gd.particles.size(); ++j)
      index(f + ".particles[" + std::to_string(j) + "]", gd.particles[j]);
    if (!gd.evaluate) fail(f, ".evaluate must be set");
    requireNonNegative(f + ".compliance", gd.compliance);
  }
}

}  // namespace chimera::pbd
