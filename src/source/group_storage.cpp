// Group storage: adding and removing groups, each owning contiguous ranges of every array.
#include <cmath>
#include <utility>

#include "world_state.h"

namespace chimera::pbd {

namespace {

template <class T>
void eraseRange(std::vector<T>& v, Range r) {
  v.erase(v.begin() + r.first, v.begin() + r.end());
}

}  // namespace

GroupHandle ParticleWorld::Impl::add(const GroupDef& def) {
  validateGroup(def);  // throws before anything changes
  active.clear();      // the last sub-step's contacts refer to the old layout

  const std::uint32_t dense = static_cast<std::uint32_t>(groups.size());
  const std::uint32_t base = static_cast<std::uint32_t>(x.size());
  const std::uint32_t n = static_cast<std::uint32_t>(def.particles.size());

  GroupRec rec;
  rec.particles = {base, n};
  rec.material = def.material;
  rec.collideGroups = def.collideWithGroups;
  rec.collideColliders = def.collideWithColliders;
  rec.collideProxies = def.collideWithProxies;
  rec.filter = def.filter;
  rec.owner = def.owner;
  rec.sensor = def.sensor;
  rec.quarantined = false;

  for (const ParticleDef& p : def.particles) {
    x.push_back(p.position);
    xPrev.push_back(p.position);
    corr.push_back(Vec3::Zero());
    xHome.push_back(p.position);
    v.push_back(p.pinned ? Vec3::Zero() : p.velocity);
    vSub.push_back(Vec3::Zero());
    contactCorr.push_back(Vec3::Zero());
    xStart.push_back(p.position);
    vStart.push_back(Vec3::Zero());
    mass.push_back(p.mass);
    invMassBase.push_back(p.pinned ? 0.0f : 1.0f / p.mass);
    w.push_back(invMassBase.back());
    hotDirty = true;
    radius.push_back(p.radius);
    owner.push_back(dense);
    rigidOf.push_back(kNone);
    hashActive.push_back(def.collideWithGroups ? 1 : 0);
  }

  rec.distances = {static_cast<std::uint32_t>(distances.size()),
                   static_cast<std::uint32_t>(def.distances.size())};
  std::vector<std::uint8_t> colours;
  const std::vector<std::uint32_t> order = colourOrder(def.distances, n, colours);
  distanceSlot.resize(distances.size() + def.distances.size());
  for (std::uint32_t k : order) {
    const DistanceDef& d = def.distances[k];
    const float rest = d.restLength >= 0.0f
                           ? d.restLength
                           : (def.particles[d.a].position - def.particles[d.b].position).norm();
    const bool simple =
        d.kind == DistanceKind::Equal && std::isinf(d.breakForce) && std::isinf(d.breakStrain);
    distanceSlot[rec.distances.first + k] = static_cast<std::uint32_t>(distances.size());
    distances.push_back({base + d.a, base + d.b, rest, d.compliance, 0.0f, d.breakForce,
                         d.breakStrain, k, d.kind, false, simple, colours[k]});
  }

  rec.volumes = {static_cast<std::uint32_t>(volumes.size()),
                 static_cast<std::uint32_t>(def.volumes.size())};
  for (const VolumeDef& vd : def.volumes) {
    const float rest =
        std::isnan(vd.restVolume)
            ? tetraVolume(def.particles[vd.p[0]].position, def.particles[vd.p[1]].position,
                          def.particles[vd.p[2]].position, def.particles[vd.p[3]].position)
            : vd.restVolume;
    volumes.push_back({{base + vd.p[0], base + vd.p[1], base + vd.p[2], base + vd.p[3]},
                       rest,
                       vd.compliance,
                       0.0f});
  }

  rec.attachments = {static_cast<std::uint32_t>(attachments.size()),
                     static_cast<std::uint32_t>(def.attachments.size())};
  for (const AttachmentDef& a : def.attachments)
    attachments.push_back({base + a.particle, a.target, a.compliance, 0.0f});

  rec.shapes = {static_cast<std::uint32_t>(shapes.size()),
                static_cast<std::uint32_t>(def.shapeMatches.size())};
  for (const ShapeMatchDef& s : def.shapeMatches) {
    ShapeC sc;
    sc.members = {static_cast<std::uint32_t>(shapeIdx.size()), 0};
    sc.stiffness = s.stiffness;
    sc.q = Quat::Identity();
    sc.mass = 0.0f;
    Vec3 c = Vec3::Zero();
    auto each = [&](auto&& f) {
      if (s.particles.empty())
        for (std::uint32_t i = 0; i < n; ++i) f(i);
      else
        for (std::uint32_t i : s.particles) f(i);
    };
    bool anyPinned = false;
    each([&](std::uint32_t i) {
      sc.mass += def.particles[i].mass;
      c += def.particles[i].mass * def.particles[i].position;
      anyPinned = anyPinned || def.particles[i].pinned;
    });
    c /= sc.mass;
    each([&](std::uint32_t i) {
      shapeIdx.push_back(base + i);
      shapeRest.push_back(def.particles[i].position - c);
      ++sc.members.count;
    });
    sc.rigid = s.stiffness >= 1.0f && !anyPinned;
    const std::uint32_t sIndex = static_cast<std::uint32_t>(shapes.size());
    if (sc.rigid)
      each([&](std::uint32_t i) {
        if (rigidOf[base + i] == kNone) rigidOf[base + i] = sIndex;
      });
    shapes.push_back(sc);
    RigidBodyState body;
    if (sc.rigid)
      each([&](std::uint32_t i) {
        if (rigidOf[base + i] == sIndex) body.mass += def.particles[i].mass;
      });
    body.invMass = body.mass > 0.0f ? 1.0f / body.mass : 0.0f;
    bodies.push_back(body);
  }

  rec.generals = {static_cast<std::uint32_t>(generals.size()),
                  static_cast<std::uint32_t>(def.generals.size())};
  for (const GeneralDef& gd : def.generals) {
    GeneralC gc{{static_cast<std::uint32_t>(generalIdx.size()),
                 static_cast<std::uint32_t>(gd.particles.size())},
                gd.evaluate,
                gd.inequality,
                gd.compliance,
                0.0f};
    for (std::uint32_t i : gd.particles) generalIdx.push_back(base + i);
    generals.push_back(std::move(gc));
    if (genX.size() < gd.particles.size()) {
      genX.resize(gd.particles.size());
      genGrad.resize(gd.particles.size());
      genW.resize(gd.particles.size());
    }
  }
  broken.reserve(distances.size());

  const GroupHandle handle = groupSlots.acquire();
  if (handle.index == slotDense.size()) slotDense.push_back(kNone);
  slotDense[handle.index] = dense;
  rec.slot = handle.index;
  groups.push_back(rec);
  if (rec.sensor) ++sensorGroups;
  return handle;
}

void ParticleWorld::Impl::remove(GroupHandle g) {
  const std::uint32_t dense = denseOf(g);
  removeJointsOf(JointEndC::Kind::Group, g.index);
  active.clear();  // the last sub-step's contacts refer to the old layout
  const GroupRec rec = groups[dense];
  const std::uint32_t pShift = rec.particles.count;

  for (auto* arr : {&x, &xPrev, &xHome, &corr, &v, &vSub, &contactCorr, &xStart, &vStart})
    eraseRange(*arr, rec.particles);
  for (auto* arr : {&mass, &invMassBase, &w, &radius}) eraseRange(*arr, rec.particles);
  eraseRange(owner, rec.particles);
  eraseRange(rigidOf, rec.particles);
  eraseRange(hashActive, rec.particles);

  // Member ranges of shape and general constraints, removed with their owners.
  Range shapeMembers{0, 0}, generalMembers{0, 0};
  if (rec.shapes.count) {
    shapeMembers.first = shapes[rec.shapes.first].members.first;
    const ShapeC& last = shapes[rec.shapes.end() - 1];
    shapeMembers.count = last.members.end() - shapeMembers.first;
  }
  if (rec.generals.count) {
    generalMembers.first = generals[rec.generals.first].members.first;
    const GeneralC& last = generals[rec.generals.end() - 1];
    generalMembers.count = last.members.end() - generalMembers.first;
  }
  eraseRange(distances, rec.distances);
  hotDirty = true;
  eraseRange(distanceSlot, rec.distances);
  for (std::uint32_t k = rec.distances.first; k < distanceSlot.size(); ++k)
    distanceSlot[k] -= rec.distances.count;
  eraseRange(volumes, rec.volumes);
  eraseRange(attachments, rec.attachments);
  eraseRange(shapes, rec.shapes);
  eraseRange(bodies, rec.shapes);
  eraseRange(generals, rec.generals);
  eraseRange(shapeIdx, shapeMembers);
  eraseRange(shapeRest, shapeMembers);
  eraseRange(generalIdx, generalMembers);

  // Everything after the removed group moves down.
  const std::uint32_t pFirst = rec.particles.first;
  auto shiftP = [&](std::uint32_t& i) {
    if (i >= pFirst) i -= pShift;
  };
  for (std::uint32_t k = rec.distances.first; k < distances.size(); ++k) {
    shiftP(distances[k].a);
    shiftP(distances[k].b);
  }
  for (std::uint32_t k = rec.volumes.first; k < volumes.size(); ++k)
    for (auto& p : volumes[k].p) shiftP(p);
  for (std::uint32_t k = rec.attachments.first; k < attachments.size(); ++k)
    shiftP(attachments[k].particle);
  for (std::uint32_t k = shapeMembers.first; k < shapeIdx.size(); ++k) shiftP(shapeIdx[k]);
  for (std::uint32_t k = generalMembers.first; k < generalIdx.size(); ++k) shiftP(generalIdx[k]);
  for (std::uint32_t k = rec.shapes.first; k < shapes.size(); ++k)
    shapes[k].members.first -= shapeMembers.count;
  for (std::uint32_t k = rec.generals.first; k < generals.size(); ++k)
    generals[k].members.first -= generalMembers.count;
  for (std::uint32_t i = pFirst; i < owner.size(); ++i) {
    --owner[i];
    if (rigidOf[i] != kNone) rigidOf[i] -= rec.shapes.count;
  }

  std::erase_if(proxyAttachments, [dense](const ProxyAttachC& a) { return a.owner == dense; });
  for (ProxyAttachC& a : proxyAttachments) {
    if (a.owner > dense) --a.owner;
    shiftP(a.particle);
  }

  if (groups[dense].sensor) --sensorGroups;
  groups.erase(groups.begin() + dense);
  for (std::uint32_t k = dense; k < groups.size(); ++k) {
    GroupRec& r = groups[k];
    r.particles.first -= pShift;
    r.distances.first -= rec.distances.count;
    r.volumes.first -= rec.volumes.count;
    r.attachments.first -= rec.attachments.count;
    r.shapes.first -= rec.shapes.count;
    r.generals.first -= rec.generals.count;
    slotDense[r.slot] = k;
  }
  slotDense[rec.slot] = kNone;
  groupSlots.release(rec.slot);
}

}  // namespace chimera::pbd
