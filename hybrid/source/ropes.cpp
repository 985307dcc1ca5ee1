// Ropes: chains of particles, optionally pinned two-way to rigid bodies through their proxies.
#include "world_impl.h"

#include <cmath>

namespace chimera {

using detail::Body;
using detail::fail;
using detail::kNone;
using detail::particleMaterial;

void detail::validateRopeDefinition(const RopeDef& def) {
  if (def.points.size() < 2) fail("RopeDef.points has ", def.points.size(), " points; need >= 2");
  for (std::size_t i = 0; i < def.points.size(); ++i)
    if (!def.points[i].allFinite()) fail("RopeDef.points[", i, "] is not finite");
  validateRopeDefLimits(def);
  if (!std::isfinite(def.mass) || !(def.mass > 0.0f))
    fail("RopeDef.mass = ", def.mass, " must be finite and > 0");
  if (!std::isfinite(def.radius) || !(def.radius > 0.0f))
    fail("RopeDef.radius = ", def.radius, " must be finite and > 0");
  if (!std::isfinite(def.compliance) || def.compliance < 0.0f)
    fail("RopeDef.compliance = ", def.compliance, " must be finite and >= 0");
}

pbd::GroupDef detail::ropeGroupDef(const RopeDef& def) {
  pbd::GroupDef g;
  for (const Vec3& p : def.points) {
    pbd::ParticleDef pd;
    pd.position = p;
    pd.mass = def.mass;
    pd.radius = def.radius;
    g.particles.push_back(pd);
  }
  for (std::uint32_t i = 0; i + 1 < def.points.size(); ++i) {
    pbd::DistanceDef d;
    d.a = i;
    d.b = i + 1;
    d.compliance = def.compliance;
    g.distances.push_back(d);
  }
  g.material = particleMaterial(def.material);
  g.filter = def.filter;
  return g;
}

RopeId HybridWorld::createRope(const RopeDef& def) {
  Impl& w = *impl_;
  detail::validateRopeDefinition(def);
  std::uint32_t ends[2] = {kNone, kNone};
  const BodyId ids[2] = {def.startBody, def.endBody};
  for (int k = 0; k < 2; ++k) {
    if (!ids[k].isSet()) continue;
    ends[k] = w.indexOf(ids[k]);
    if (w.bodies[ends[k]].rep != Representation::Rigid)
      fail("RopeDef: body (index ", ends[k], ") must be rigid to be pinned");
  }
  const pbd::GroupDef g = detail::ropeGroupDef(def);
  const pbd::GroupHandle group = w.particles.addGroup(g);
  w.layoutChanged = true;
  // Also when the pins below are refused: the group was added and removed again, which may
  // have moved the particle storage.
  ++w.structureVersion;
  const std::uint32_t particleOf[2] = {0, std::uint32_t(def.points.size() - 1)};
  const Vec3 locals[2] = {def.startLocal, def.endLocal};
  try {
    for (int k = 0; k < 2; ++k) {
      if (ends[k] == kNone) continue;
      Body& b = w.bodies[ends[k]];
      if (!w.ensureProxy(b).isSet()) fail("RopeDef: body (index ", ends[k], ") has no proxy shape");
      w.particles.attachToProxy(group, particleOf[k], b.proxy.handle, locals[k], 0.0f);
    }
  } catch (...) {
    w.particles.removeGroup(group);
    throw;
  }
  for (int k = 0; k < 2; ++k)
    if (ends[k] != kNone) ++w.bodies[ends[k]].proxy.ropePins;
  const RopeId id = w.ropeSlots.acquire();
  if (id.index == w.ropes.size()) w.ropes.emplace_back();
  w.ropes[id.index] = {group, ends[0], ends[1], def};
  return id;
}

std::span<const Vec3> HybridWorld::ropePositions(RopeId id) const {
  return impl_->particles.positions(impl_->ropes[impl_->ropeIndex(id)].group);
}

void HybridWorld::destroyRope(RopeId id) {
  Impl& w = *impl_;
  detail::Rope& r = w.ropes[w.ropeIndex(id)];
  for (const std::uint32_t end : {r.startBody, r.endBody})
    if (end != kNone) --w.bodies[end].proxy.ropePins;
  w.particles.removeGroup(r.group);  // and its pins to the proxies
  w.layoutChanged = true;
  ++w.structureVersion;
  r = detail::Rope{};
  w.ropeSlots.release(id.index);
}

}  // namespace chimera
