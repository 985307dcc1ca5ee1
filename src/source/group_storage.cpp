// Group storage: adding and removing groups, each owning contiguous ranges of every array.
#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <type_traits>
#include <utility>

#include "world_state.h"

namespace chimera::pbd {

GroupHandle ParticleWorld::Impl::add(const GroupDef& def) {
  syncLambdas();       // before `distances` grows
  validateGroup(def);  // throws before anything changes
  clearActive();       // the last sub-step's contacts refer to the old layout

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

  const bool mayFitGroup =
      (!def.distances.empty() || !def.shapeMatches.empty() || !def.volumes.empty()) &&
      def.attachments.empty();
  const bool loose = def.distances.empty() && def.shapeMatches.empty() && def.volumes.empty() &&
                     def.attachments.empty() && def.generals.empty();
  // One attribute array at a time (sized once, then written): a switch adds a 125-particle
  // group, and 17 push_backs per particle were a quarter of a switch to particles.
  const std::size_t end = std::size_t(base) + n;
  for (std::vector<Vec3>* a : {&x, &xPrev, &xHome, &xStart, &v}) a->resize(end);
  for (std::vector<float>* a : {&mass, &w, &radius}) a->resize(end);
  for (std::uint32_t i = 0; i < n; ++i) {
    const ParticleDef& p = def.particles[i];
    const std::size_t k = std::size_t(base) + i;
    x[k] = p.position;
    xPrev[k] = p.position;
    xHome[k] = p.position;
    xStart[k] = p.position;
    v[k] = p.pinned ? Vec3::Zero() : p.velocity;
    mass[k] = p.mass;
    w[k] = p.pinned ? 0.0f : 1.0f / p.mass;
    radius[k] = p.radius;
  }
  for (std::vector<Vec3>* a : {&corr, &vSub, &contactCorr}) a->resize(end, Vec3::Zero());
  owner.resize(end, dense);
  rigidOf.resize(end, kNone);
  hashActive.resize(end, def.collideWithGroups ? 1 : 0);
  particleFlags.resize(end, static_cast<std::uint8_t>((mayFitGroup ? kMayFit : 0) |
                                                     (loose ? kLoose : 0)));
  for (std::uint32_t i = 0; i < n; ++i)
    if (def.particles[i].pinned) particleFlags[std::size_t(base) + i] |= kPinned;
  if (n > 0) hotDirty = true;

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

// O(1): the group is marked dead and its handle released; its particles and constraints stay
// where they are (nothing reads them: the handle is stale, and whole-world queries skip dead
// groups) until compact() drops them before the next step.
void ParticleWorld::Impl::remove(GroupHandle g) {
  const std::uint32_t dense = denseOf(g);
  removeJointsOf(JointEndC::Kind::Group, g.index);
  clearActive();  // the last sub-step's contacts refer to the old layout
  GroupRec& rec = groups[dense];
  rec.dead = true;
  ++deadGroups;
  deadParticles += rec.particles.count;
  if (rec.sensor) --sensorGroups;
  slotDense[rec.slot] = kNone;
  groupSlots.release(rec.slot);
}

namespace {

static_assert(sizeof(Vec3) == 3 * sizeof(float), "Vec3 is three packed floats");

// Moves [from, from + n) of `v` down to `to` (to <= from); overlapping ranges are fine.
template <class T>
void moveDown(std::vector<T>& v, std::uint32_t from, std::uint32_t n, std::uint32_t to) {
  if (from == to) return;
  if constexpr (std::is_same_v<T, Vec3>) {
    // Eigen declares Vec3's copy, so std::move copied it float by float (most of compact()'s
    // instructions); moved as the floats it is made of, it is one memmove. Same bytes.
    float* f = v.data()->data();
    std::move(f + 3 * std::size_t(from), f + 3 * (std::size_t(from) + n), f + 3 * std::size_t(to));
  } else {
    std::move(v.begin() + from, v.begin() + from + n, v.begin() + to);
  }
}

template <class T>
void truncate(std::vector<T>& v, std::uint32_t n) {
  v.erase(v.begin() + n, v.end());
}

}  // namespace

// One pass from the first dead group to the end: every live group's ranges move down over the
// dead ones in order, and its indices (particles, owner, rigidOf, member ranges, distance slots)
// shift by what was dropped before it. Groups keep their creation order and each array keeps its
// order, so the layout, and every sweep order of the solver, is the one the eager removal of
// each group would have given: results are bit-identical. Cost: O(particles and constraints
// after the first dead group), once for all the removals since the last step, in place.
void ParticleWorld::Impl::compact() {
  if (deadGroups == 0) return;
  syncLambdas();  // before `distances` moves
  std::uint32_t first = 0;
  while (!groups[first].dead) ++first;
  const GroupRec& f = groups[first];
  // Write cursors: where the first dead group's ranges begin.
  std::uint32_t pW = f.particles.first, dW = f.distances.first, vW = f.volumes.first,
                aW = f.attachments.first, sW = f.shapes.first, gW = f.generals.first;
  std::uint32_t smW = sW > 0 ? shapes[sW - 1].members.end() : 0;
  std::uint32_t gmW = gW > 0 ? generals[gW - 1].members.end() : 0;
  if (compactShift.size() < groups.size()) {
    compactShift.resize(groups.size());
    compactDense.resize(groups.size());
  }
  std::uint32_t dense = first;
  for (std::uint32_t k = first; k < groups.size(); ++k) {
    GroupRec& r = groups[k];
    if (r.dead) {
      compactDense[k] = kNone;
      continue;
    }
    const std::uint32_t pShift = r.particles.first - pW;
    const std::uint32_t dShift = r.distances.first - dW;
    const std::uint32_t sShift = r.shapes.first - sW;
    compactShift[k] = pShift;
    compactDense[k] = dense;

    const Range p = r.particles;
    for (auto* arr : {&x, &xPrev, &xHome, &corr, &v, &vSub, &contactCorr, &xStart})
      moveDown(*arr, p.first, p.count, pW);
    for (auto* arr : {&mass, &w, &radius}) moveDown(*arr, p.first, p.count, pW);
    moveDown(owner, p.first, p.count, pW);
    moveDown(rigidOf, p.first, p.count, pW);
    moveDown(hashActive, p.first, p.count, pW);
    moveDown(particleFlags, p.first, p.count, pW);
    for (std::uint32_t i = pW; i < pW + p.count; ++i) {
      owner[i] = dense;
      if (rigidOf[i] != kNone) rigidOf[i] -= sShift;
    }

    moveDown(distances, r.distances.first, r.distances.count, dW);
    moveDown(distanceSlot, r.distances.first, r.distances.count, dW);
    for (std::uint32_t k2 = dW; k2 < dW + r.distances.count; ++k2) {
      distances[k2].a -= pShift;
      distances[k2].b -= pShift;
      distanceSlot[k2] -= dShift;
    }
    moveDown(volumes, r.volumes.first, r.volumes.count, vW);
    for (std::uint32_t k2 = vW; k2 < vW + r.volumes.count; ++k2)
      for (auto& q : volumes[k2].p) q -= pShift;
    moveDown(attachments, r.attachments.first, r.attachments.count, aW);
    for (std::uint32_t k2 = aW; k2 < aW + r.attachments.count; ++k2)
      attachments[k2].particle -= pShift;

    if (r.shapes.count) {
      const std::uint32_t m0 = shapes[r.shapes.first].members.first;
      const std::uint32_t mn = shapes[r.shapes.end() - 1].members.end() - m0;
      moveDown(shapeIdx, m0, mn, smW);
      moveDown(shapeRest, m0, mn, smW);
      for (std::uint32_t k2 = smW; k2 < smW + mn; ++k2) shapeIdx[k2] -= pShift;
      for (std::uint32_t k2 = r.shapes.first; k2 < r.shapes.end(); ++k2)
        shapes[k2].members.first -= m0 - smW;
      smW += mn;
    }
    moveDown(shapes, r.shapes.first, r.shapes.count, sW);
    moveDown(bodies, r.shapes.first, r.shapes.count, sW);

    if (r.generals.count) {
      const std::uint32_t m0 = generals[r.generals.first].members.first;
      const std::uint32_t mn = generals[r.generals.end() - 1].members.end() - m0;
      moveDown(generalIdx, m0, mn, gmW);
      for (std::uint32_t k2 = gmW; k2 < gmW + mn; ++k2) generalIdx[k2] -= pShift;
      for (std::uint32_t k2 = r.generals.first; k2 < r.generals.end(); ++k2)
        generals[k2].members.first -= m0 - gmW;
      gmW += mn;
    }
    moveDown(generals, r.generals.first, r.generals.count, gW);

    r.particles.first = pW;
    r.distances.first = dW;
    r.volumes.first = vW;
    r.attachments.first = aW;
    r.shapes.first = sW;
    r.generals.first = gW;
    pW += p.count;
    dW += r.distances.count;
    vW += r.volumes.count;
    aW += r.attachments.count;
    sW += r.shapes.count;
    gW += r.generals.count;
    ++dense;
  }

  for (auto* arr : {&x, &xPrev, &xHome, &corr, &v, &vSub, &contactCorr, &xStart})
    truncate(*arr, pW);
  for (auto* arr : {&mass, &w, &radius}) truncate(*arr, pW);
  truncate(owner, pW);
  truncate(rigidOf, pW);
  truncate(hashActive, pW);
  truncate(particleFlags, pW);
  truncate(distances, dW);
  truncate(distanceSlot, dW);
  truncate(volumes, vW);
  truncate(attachments, aW);
  truncate(shapes, sW);
  truncate(bodies, sW);
  truncate(shapeIdx, smW);
  truncate(shapeRest, smW);
  truncate(generals, gW);
  truncate(generalIdx, gmW);
  hotDirty = true;

  // Proxy attachments of dead groups go; the others follow their group.
  std::erase_if(proxyAttachments, [&](const ProxyAttachC& a) { return groups[a.owner].dead; });
  for (ProxyAttachC& a : proxyAttachments)
    if (a.owner >= first) {
      a.particle -= compactShift[a.owner];
      a.owner = compactDense[a.owner];
    }

  std::erase_if(groups, [](const GroupRec& r) { return r.dead; });
  for (std::uint32_t k = first; k < groups.size(); ++k) slotDense[groups[k].slot] = k;
  deadGroups = 0;
  deadParticles = 0;
  ++positionsVersion;  // dense indices moved: cached bounds are stale
}

}  // namespace chimera::pbd
