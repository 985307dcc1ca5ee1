// The particle world's public interface: construction, groups, colliders, state and queries.
#include <chimera/pbd/particle_world.h>

#include <algorithm>
#include <cmath>

#include "world_state.h"

namespace chimera::pbd {

using detail::requireFinite;
using detail::requireNonNegative;

namespace {

// A group's slice of one per-particle array.
template <class T>
std::span<const T> ofGroup(const std::vector<T>& perParticle, const GroupRec& g) {
  return {perParticle.data() + g.particles.first, g.particles.count};
}

}  // namespace

ParticleWorld::ParticleWorld(const WorldSettings& s) : impl_(std::make_unique<Impl>()) {
  requireFinite("WorldSettings.gravity", s.gravity);
  if (s.substeps < 1) fail("WorldSettings.substeps must be >= 1, got ", s.substeps);
  requireNonNegative("WorldSettings.linearDamping", s.linearDamping);
  requireNonNegative("WorldSettings.restitutionThresholdFactor", s.restitutionThresholdFactor);
  requireNonNegative("WorldSettings.contactMargin", s.contactMargin);
  requireNonNegative("WorldSettings.preStabilizationTolerance", s.preStabilizationTolerance);
  requireNonNegative("WorldSettings.maxSubstepTravel", s.maxSubstepTravel);
  if (s.preStabilizationIterations < 0)
    fail("WorldSettings.preStabilizationIterations must be >= 0, got ",
         s.preStabilizationIterations);
  if (s.threads < 1 || s.threads > 256)
    fail("WorldSettings.threads must be in [1, 256], got ", s.threads);
  impl_->settings = s;
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  // The distance sweep's AVX encoding where the CPU has it (same bits as SSE2's).
  impl_->sweepAvx = __builtin_cpu_supports("avx") != 0;
#endif
  if (s.threads > 1) impl_->pool = std::make_unique<ThreadPool>(s.threads);
}

void ParticleWorld::setJobSystem(JobSystem* jobs) {
  impl_->userJobs = jobs;
}

JobSystem* ParticleWorld::jobSystem() const {
  return impl_->jobs();
}

ParticleWorld::~ParticleWorld() = default;
ParticleWorld::ParticleWorld(ParticleWorld&&) noexcept = default;
ParticleWorld& ParticleWorld::operator=(ParticleWorld&&) noexcept = default;

const WorldSettings& ParticleWorld::settings() const {
  return impl_->settings;
}

GroupHandle ParticleWorld::addGroup(const GroupDef& def) {
  return impl_->add(def);
}
void ParticleWorld::removeGroup(GroupHandle g) {
  impl_->remove(g);
}

void ParticleWorld::compact() {
  impl_->compact();
}

bool ParticleWorld::contains(GroupHandle g) const {
  return impl_->groupSlots.contains(g);
}

std::vector<GroupHandle> ParticleWorld::groups() const {
  std::vector<GroupHandle> out;
  out.reserve(impl_->groups.size() - impl_->deadGroups);
  for (std::uint32_t k = 0; k < impl_->groups.size(); ++k)
    if (!impl_->groups[k].dead) out.push_back(impl_->handleOf(k));
  return out;
}

ColliderHandle ParticleWorld::addCollider(const Collider& c) {
  impl_->validateCollider(c);
  Collider stored = c;
  stored.normal.normalize();
  stored.pose.orientation.normalize();
  const ColliderHandle handle = impl_->colliderSlots.acquire();
  if (handle.index == impl_->colliders.size()) impl_->colliders.emplace_back();
  ColliderRec& rec = impl_->colliders[handle.index];
  rec.collider = stored;
  rec.alive = true;
  return handle;
}

void ParticleWorld::setIgnoredPairs(std::span<const std::array<std::uint32_t, 2>> pairs) {
  std::vector<std::uint64_t> keys;
  keys.reserve(pairs.size());
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const auto [a, b] = pairs[k];
    if (a == ~0u || b == ~0u || a == b)
      chimera::detail::fail("setIgnoredPairs: pairs[", k, "] = (", a, ", ", b,
                            ") must name two different owners other than ~0u");
    keys.push_back(a < b ? (std::uint64_t(a) << 32) | b : (std::uint64_t(b) << 32) | a);
  }
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  impl_->ignoredPairs = std::move(keys);
}

void ParticleWorld::removeCollider(ColliderHandle c) {
  ColliderRec& rec = impl_->colliderRec(c);
  rec.alive = false;
  impl_->colliderSlots.release(c.index);
}

void ParticleWorld::setColliderPose(ColliderHandle c, const Pose& pose) {
  ColliderRec& rec = impl_->colliderRec(c);
  Collider moved = rec.collider;
  moved.pose = pose;
  impl_->validateCollider(moved);
  moved.pose.orientation.normalize();
  rec.collider = moved;
}

std::uint32_t ParticleWorld::contactCount(GroupHandle g) const {
  Impl& m = *impl_;
  const std::uint32_t dense = m.denseOf(g);
  if (m.countedVersion != m.activeVersion) {
    // A contact counts for both groups it joins (particles of one group never collide).
    m.contactsOfGroup.assign(m.groups.size(), 0u);
    for (const ActiveContact& c : m.active) {
      ++m.contactsOfGroup[m.owner[c.a]];
      if (c.b != kNone && m.owner[c.b] != m.owner[c.a]) ++m.contactsOfGroup[m.owner[c.b]];
    }
    m.countedVersion = m.activeVersion;
  }
  return m.contactsOfGroup[dense];
}

std::uint32_t ParticleWorld::particleCount(GroupHandle g) const {
  return impl_->group(g).particles.count;
}
std::uint32_t ParticleWorld::particleCount() const {
  return static_cast<std::uint32_t>(impl_->x.size()) - impl_->deadParticles;
}

namespace {
template <class T, class A>
std::size_t heapBytes(const std::vector<T, A>& v) {
  return v.capacity() * sizeof(T);
}
template <class... V>
std::size_t heapBytes(const V&... v) {
  return (heapBytes(v) + ...);
}
std::size_t colliderBytes(const Collider& c) {
  return heapBytes(c.planes);  // a mesh is shared with the caller: not the world's
}
}  // namespace

MemoryUsage ParticleWorld::memoryUsage() const {
  const Impl& m = *impl_;
  MemoryUsage u;
  u.particles = heapBytes(m.x, m.xPrev, m.xHome, m.corr, m.v, m.vSub, m.xStart) +
                heapBytes(m.mass, m.w, m.radius, m.owner, m.rigidOf, m.hashActive, m.particleFlags,
                          m.contactCorr);
  u.constraints =
      heapBytes(m.distances, m.distanceSlot, m.hotOffA, m.hotOffB, m.hotRest, m.hotKa, m.hotKb,
                m.hotInvDenom, m.hotLambda, m.sweepSegments, m.volumes, m.attachments, m.shapes,
                m.shapeIdx, m.shapeRest, m.generals, m.generalIdx) +
      heapBytes(m.groups, m.ignoredPairs, m.slotDense, m.colliders, m.proxies, m.proxyAttachments,
                m.joints, m.bodies, m.broken, m.genX, m.genGrad, m.genW) +
      m.groupSlots.memoryBytes() + m.colliderSlots.memoryBytes() + m.proxySlots.memoryBytes() +
      m.jointSlots.memoryBytes();
  for (const ColliderRec& c : m.colliders) u.constraints += colliderBytes(c.collider);
  for (const ProxyRec& p : m.proxies) {
    u.constraints += heapBytes(p.shapes);
    for (const Collider& c : p.shapes) u.constraints += colliderBytes(c);
  }
  for (const BodyJointC& j : m.joints) u.constraints += heapBytes(j.a.rest, j.b.rest);
  u.contacts =
      m.hash.memoryBytes() +
      heapBytes(m.pairs, m.pairChunks, m.statics, m.active, m.sensorPairs, m.sensorStatics,
                m.sensorProxyCands, m.proxyCands, m.groupCentre, m.groupRadius) +
      heapBytes(m.summaryAcc, m.summaryHead, m.summaries, m.contactsOfGroup, m.warmPrev,
                m.warmIndex) +
      heapBytes(m.islandParent, m.nodeSlot, m.contactIsland, m.islandNodes, m.islandFlag,
                m.islandRef, m.islandElastic, m.islandA, m.islandB) +
      heapBytes(m.nodeV, m.nodeW, m.nodeVe, m.nodeWe, m.proxyImpulseEntry, m.proxyImpulseElastic,
                m.preMoved, m.preMovedGroups, m.contactNormalElastic, m.contactFrictionElastic) +
      heapBytes(m.preSlots);
  u.contacts += heapBytes(m.bodyContacts);  // the velocity pass's contacts per rigid cluster
  for (const auto& chunk : m.pairChunks) u.contacts += heapBytes(chunk);
  u.other = heapBytes(m.sweep, m.sweepRanges, m.sweepPhases, m.boundsOfGroup, m.boundsStamp,
                      m.compactShift, m.compactDense, m.report.quarantined);
  return u;
}

std::span<const Vec3> ParticleWorld::positions(GroupHandle g) const {
  return ofGroup(impl_->x, impl_->group(g));
}
std::span<const Vec3> ParticleWorld::velocities(GroupHandle g) const {
  return ofGroup(impl_->v, impl_->group(g));
}
std::span<const float> ParticleWorld::masses(GroupHandle g) const {
  return ofGroup(impl_->mass, impl_->group(g));
}
std::span<const float> ParticleWorld::inverseMasses(GroupHandle g) const {
  return ofGroup(impl_->w, impl_->group(g));
}
std::span<const float> ParticleWorld::radii(GroupHandle g) const {
  return ofGroup(impl_->radius, impl_->group(g));
}

void ParticleWorld::setPositions(GroupHandle g, std::span<const Vec3> x) {
  GroupRec& rec = impl_->group(g);
  if (x.size() != rec.particles.count)
    fail("setPositions: got ", x.size(), " positions for a group of ", rec.particles.count);
  for (std::size_t i = 0; i < x.size(); ++i)
    if (!x[i].allFinite()) fail("setPositions: x[", i, "] must be finite, got ", detail::str(x[i]));
  for (std::uint32_t k = 0; k < rec.particles.count; ++k) {
    const std::uint32_t i = rec.particles.first + k;
    impl_->x[i] = x[k];
    impl_->xPrev[i] = x[k];
    impl_->w[i] = impl_->baseInvMass(i);
    impl_->hotDirty = true;
  }
  rec.quarantined = false;
  ++impl_->positionsVersion;  // cached bounds
  impl_->untrack(rec);
}

void ParticleWorld::setVelocities(GroupHandle g, std::span<const Vec3> v) {
  GroupRec& rec = impl_->group(g);
  if (v.size() != rec.particles.count)
    fail("setVelocities: got ", v.size(), " velocities for a group of ", rec.particles.count);
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!v[i].allFinite())
      fail("setVelocities: v[", i, "] must be finite, got ", detail::str(v[i]));
  for (std::uint32_t k = 0; k < rec.particles.count; ++k) {
    const std::uint32_t i = rec.particles.first + k;
    impl_->w[i] = impl_->baseInvMass(i);
    impl_->hotDirty = true;
    impl_->v[i] = impl_->w[i] > 0.0f ? v[k] : Vec3::Zero();
  }
  rec.quarantined = false;
  impl_->untrack(rec);
}

void ParticleWorld::applyImpulse(GroupHandle g, std::uint32_t particle, const Vec3& impulse) {
  const GroupRec& rec = impl_->group(g);
  if (particle >= rec.particles.count)
    fail("applyImpulse: particle ", particle, " is out of range (the group has ",
         rec.particles.count, ")");
  requireFinite("applyImpulse: impulse", impulse);
  const std::uint32_t i = rec.particles.first + particle;
  impl_->v[i] += impl_->w[i] * impulse;
  impl_->untrack(rec);
}

void ParticleWorld::setAttachmentTarget(GroupHandle g, std::uint32_t attachment,
                                        const Vec3& target) {
  const GroupRec& rec = impl_->group(g);
  if (attachment >= rec.attachments.count)
    fail("setAttachmentTarget: attachment ", attachment, " is out of range (the group has ",
         rec.attachments.count, ")");
  requireFinite("setAttachmentTarget: target", target);
  impl_->attachments[rec.attachments.first + attachment].target = target;
}

bool ParticleWorld::isQuarantined(GroupHandle g) const {
  return impl_->group(g).quarantined;
}

float ParticleWorld::mass(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  float m = 0.0f;
  for (std::uint32_t i = r.first; i < r.end(); ++i) m += impl_->mass[i];
  return m;
}

Vec3 ParticleWorld::centerOfMass(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  Vec3 c = Vec3::Zero();
  float m = 0.0f;
  for (std::uint32_t i = r.first; i < r.end(); ++i) {
    c += impl_->mass[i] * impl_->x[i];
    m += impl_->mass[i];
  }
  return c / m;
}

Vec3 ParticleWorld::linearMomentum(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  Vec3 p = Vec3::Zero();
  for (std::uint32_t i = r.first; i < r.end(); ++i)
    if (impl_->w[i] > 0.0f) p += impl_->mass[i] * impl_->v[i];
  return p;
}

Vec3 ParticleWorld::angularMomentum(GroupHandle g, const Vec3& about) const {
  const Range r = impl_->group(g).particles;
  Vec3 l = Vec3::Zero();
  for (std::uint32_t i = r.first; i < r.end(); ++i)
    if (impl_->w[i] > 0.0f) l += impl_->mass[i] * (impl_->x[i] - about).cross(impl_->v[i]);
  return l;
}

Vec3 ParticleWorld::angularMomentum(GroupHandle g) const {
  return angularMomentum(g, centerOfMass(g));
}

float ParticleWorld::kineticEnergy(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  float e = 0.0f;
  for (std::uint32_t i = r.first; i < r.end(); ++i)
    if (impl_->w[i] > 0.0f) e += 0.5f * impl_->mass[i] * impl_->v[i].squaredNorm();
  return e;
}

double ParticleWorld::elasticEnergy(GroupHandle g) const {
  const GroupRec& rec = impl_->group(g);
  double e = 0.0;
  for (std::uint32_t k = rec.distances.first; k < rec.distances.end(); ++k) {
    const DistanceC& d = impl_->distances[k];
    if (d.broken || !(d.compliance > 0.0f)) continue;
    const float c = (impl_->x[d.a] - impl_->x[d.b]).norm() - d.rest;
    if ((d.kind == DistanceKind::AtMost && c <= 0.0f) ||
        (d.kind == DistanceKind::AtLeast && c >= 0.0f))
      continue;
    e += 0.5 * double(c) * double(c) / double(d.compliance);
  }
  return e;
}

Aabb ParticleWorld::bounds(GroupHandle g) const {
  Impl& m = *impl_;
  const std::uint32_t dense = m.denseOf(g);
  if (m.boundsStamp.size() < m.groups.size()) {
    m.boundsStamp.resize(m.groups.size(), 0);
    m.boundsOfGroup.resize(m.groups.size());
  }
  if (m.boundsStamp[dense] == m.positionsVersion) return m.boundsOfGroup[dense];
  const Range r = m.groups[dense].particles;
  Aabb box;
  for (std::uint32_t i = r.first; i < r.end(); ++i) {
    const Vec3 rad = Vec3::Constant(m.radius[i]);
    box.min = box.min.cwiseMin(m.x[i] - rad);
    box.max = box.max.cwiseMax(m.x[i] + rad);
  }
  m.boundsOfGroup[dense] = box;
  m.boundsStamp[dense] = m.positionsVersion;
  return box;
}

float ParticleWorld::distanceForce(GroupHandle g, std::uint32_t constraint) const {
  const GroupRec& rec = impl_->group(g);
  if (constraint >= rec.distances.count)
    fail("distanceForce: constraint ", constraint, " is out of range (the group has ",
         rec.distances.count, ")");
  return std::fabs(impl_->lambdaOf(impl_->distanceSlot[rec.distances.first + constraint])) /
         (impl_->lastH * impl_->lastH);
}

bool ParticleWorld::isBroken(GroupHandle g, std::uint32_t constraint) const {
  const GroupRec& rec = impl_->group(g);
  if (constraint >= rec.distances.count)
    fail("isBroken: constraint ", constraint, " is out of range (the group has ",
         rec.distances.count, ")");
  return impl_->distances[impl_->distanceSlot[rec.distances.first + constraint]].broken;
}

GroupCarry ParticleWorld::groupCarry(GroupHandle g) const {
  const Impl& m = *impl_;
  const GroupRec& rec = m.group(g);
  GroupCarry c;
  c.broken.resize(rec.distances.count);
  for (std::uint32_t k = 0; k < rec.distances.count; ++k)
    c.broken[k] = m.distances[m.distanceSlot[rec.distances.first + k]].broken ? 1 : 0;
  for (std::uint32_t k = rec.shapes.first; k < rec.shapes.end(); ++k) {
    c.rotations.push_back(m.shapes[k].q);
    c.tracked.push_back(m.bodies[k].tracked ? 1 : 0);
    c.momentum.push_back(m.bodies[k].momentum);
    c.angularMomentum.push_back(m.bodies[k].angularMomentum);
  }
  c.quarantined = rec.quarantined;
  return c;
}

void ParticleWorld::setGroupCarry(GroupHandle g, const GroupCarry& c) {
  Impl& m = *impl_;
  GroupRec& rec = m.group(g);
  if (c.broken.size() != rec.distances.count)
    fail("setGroupCarry: broken has ", c.broken.size(), " entries for ", rec.distances.count,
         " distance constraints");
  const std::size_t n = rec.shapes.count;
  if (c.rotations.size() != n || c.tracked.size() != n || c.momentum.size() != n ||
      c.angularMomentum.size() != n)
    fail("setGroupCarry: rotations, tracked, momentum and angularMomentum need ", n,
         " entries each (got ", c.rotations.size(), ", ", c.tracked.size(), ", ", c.momentum.size(),
         ", ", c.angularMomentum.size(), ")");
  for (std::size_t k = 0; k < n; ++k) {
    const float norm = c.rotations[k].norm();
    if (!std::isfinite(norm) || std::fabs(norm - 1.0f) > 1e-3f)
      fail("setGroupCarry: rotations[", k, "] has norm ", norm, "; it must be unit");
    if (!c.momentum[k].allFinite() || !c.angularMomentum[k].allFinite())
      fail("setGroupCarry: momentum[", k, "] or angularMomentum[", k, "] is not finite");
  }
  if (c.quarantined) {
    for (std::uint32_t i = rec.particles.first; i < rec.particles.end(); ++i) {
      m.w[i] = 0.0f;
      m.v[i] = Vec3::Zero();
    }
    rec.quarantined = true;
    m.untrack(rec);
  }
  for (std::uint32_t k = 0; k < rec.distances.count; ++k)
    m.distances[m.distanceSlot[rec.distances.first + k]].broken = c.broken[k] != 0;
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t s = rec.shapes.first + std::uint32_t(k);
    m.shapes[s].q = c.rotations[k];
    m.bodies[s].tracked = c.tracked[k] != 0;
    m.bodies[s].momentum = c.momentum[k];
    m.bodies[s].angularMomentum = c.angularMomentum[k];
  }
  m.hotDirty = true;  // broken flags and inverse masses feed the fast sweep's factors
}

Quat ParticleWorld::shapeMatchRotation(GroupHandle g, std::uint32_t cluster) const {
  const GroupRec& rec = impl_->group(g);
  if (cluster >= rec.shapes.count)
    fail("shapeMatchRotation: cluster ", cluster, " is out of range (the group has ",
         rec.shapes.count, ")");
  return impl_->shapes[rec.shapes.first + cluster].q;
}

float ParticleWorld::shapeMatchResidual(GroupHandle g, std::uint32_t cluster) const {
  const GroupRec& rec = impl_->group(g);
  if (cluster >= rec.shapes.count)
    fail("shapeMatchResidual: cluster ", cluster, " is out of range (the group has ",
         rec.shapes.count, ")");
  const Impl& m = *impl_;
  const ShapeC& s = m.shapes[rec.shapes.first + cluster];
  Vec3 c = Vec3::Zero();
  for (std::uint32_t k = s.members.first; k < s.members.end(); ++k)
    c += m.mass[m.shapeIdx[k]] * m.x[m.shapeIdx[k]];
  c /= s.mass;
  Mat3 a = Mat3::Zero();
  for (std::uint32_t k = s.members.first; k < s.members.end(); ++k)
    a += (m.mass[m.shapeIdx[k]] * (m.x[m.shapeIdx[k]] - c)) * m.shapeRest[k].transpose();
  Quat q = s.q;
  extractRotation(a, q, 50);
  const Mat3 r = q.toRotationMatrix();
  float residual = 0.0f;
  for (std::uint32_t k = s.members.first; k < s.members.end(); ++k) {
    const std::uint32_t i = m.shapeIdx[k];
    residual += m.mass[i] * (m.x[i] - (c + r * m.shapeRest[k])).squaredNorm();
  }
  return residual;
}

}  // namespace chimera::pbd
