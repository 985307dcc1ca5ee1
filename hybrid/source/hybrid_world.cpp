// HybridWorld: construction, static geometry, bodies, queries and actions. The step's stages
// are in step.cpp, the switches in switching.cpp, the rigid proxies in coupling.cpp.
#include "world_impl.h"

#include <BulletCollision/Gimpact/btGImpactCollisionAlgorithm.h>
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

namespace chimera {

using detail::Body;
using detail::fail;
using detail::fromBt;
using detail::kNone;
using detail::particleMaterial;

namespace {

bool finite(const Vec3& v) {
  return v.allFinite();
}

void validateMaterial(const Material& m, const char* what) {
  if (!std::isfinite(m.friction) || m.friction < 0.0f)
    fail(what, ".friction = ", m.friction, " must be finite and >= 0");
  if (!std::isfinite(m.restitution) || m.restitution < 0.0f || m.restitution > 1.0f)
    fail(what, ".restitution = ", m.restitution, " must be in [0, 1]");
}

void validatePose(const Pose& p, const char* what) {
  if (!finite(p.position))
    fail(what, ".position = (", p.position.x(), ", ", p.position.y(), ", ", p.position.z(),
         ") must be finite");
  const float n = p.orientation.norm();
  if (!std::isfinite(n) || std::fabs(n - 1.0f) > 1e-3f)
    fail(what, ".orientation has norm ", n, "; it must be a unit quaternion (within 1e-3)");
}

void validateSettings(const HybridSettings& s) {
  if (!finite(s.gravity)) fail("HybridSettings.gravity must be finite");
  if (!std::isfinite(s.fixedDt) || s.fixedDt <= 0.0f)
    fail("HybridSettings.fixedDt = ", s.fixedDt, " must be finite and > 0");
  if (s.substeps < 1) fail("HybridSettings.substeps = ", s.substeps, " must be >= 1");
  if (s.solverIterations < 1)
    fail("HybridSettings.solverIterations = ", s.solverIterations, " must be >= 1");
  if (!std::isfinite(s.contactSlop) || s.contactSlop < 0.0f)
    fail("HybridSettings.contactSlop = ", s.contactSlop, " must be finite and >= 0");
  if (!std::isfinite(s.supportMassRatio) || s.supportMassRatio < 0.0f)
    fail("HybridSettings.supportMassRatio = ", s.supportMassRatio, " must be finite and >= 0");
}

pbd::WorldSettings particleSettings(const HybridSettings& s) {
  pbd::WorldSettings p = s.particles;
  p.gravity = s.gravity;
  p.substeps = s.substeps;
  return p;
}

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
    raw(c.material.staticFriction);
    raw(c.material.kineticFriction);
    raw(c.material.restitution);
  }
};

}  // namespace

// ---------------------------------------------------------------------------------------------
// Impl

HybridWorld::Impl::Impl(const HybridSettings& s) : settings(s), particles(particleSettings(s)) {
  // The same objects, in the same order, as a plain Bullet program builds: with every body
  // rigid the two worlds evolve bit for bit alike.
  config = std::make_unique<btDefaultCollisionConfiguration>();
  if (s.planeMultipointContacts) config->setPlaneConvexMultipointIterations(3, 3);
  dispatcher = std::make_unique<btCollisionDispatcher>(config.get());
  // Dynamic triangle-mesh bodies are btGImpactMeshShape: without its algorithm registered
  // they collide with nothing. Only GImpact pairs are affected (rigid parity is unchanged).
  btGImpactCollisionAlgorithm::registerAlgorithm(dispatcher.get());
  broadphase = std::make_unique<btDbvtBroadphase>();
  solver = std::make_unique<btSequentialImpulseConstraintSolver>();
  world = std::make_unique<btDiscreteDynamicsWorld>(dispatcher.get(), broadphase.get(),
                                                    solver.get(), config.get());
  world->setGravity(detail::bt(s.gravity));
  world->getSolverInfo().m_numIterations = s.solverIterations;
  switchEvents.reserve(64);
  fractureEvents.reserve(8);
  quarantined.reserve(8);
}

HybridWorld::Impl::~Impl() {
  // Bodies leave the Bullet world before anything is destroyed (Bullet's world destructor
  // touches the broadphase proxies of the objects still in it).
  for (std::size_t i = bodies.size(); i-- > 0;)
    if (bodies[i].alive && bodies[i].rep == Representation::Rigid && !bodies[i].quarantined)
      world->removeRigidBody(bodies[i].rigid.get());
  for (std::size_t i = statics.size(); i-- > 0;) world->removeRigidBody(statics[i].body.get());
  bodies.clear();
  statics.clear();
}

std::uint32_t HybridWorld::Impl::indexOf(BodyId id) const {
  if (id.index >= bodies.size() || !bodies[id.index].alive ||
      bodies[id.index].generation != id.generation)
    fail("BodyId (index ", id.index, ", generation ", id.generation,
         ") is unknown, stale or destroyed");
  return id.index;
}

std::uint32_t HybridWorld::Impl::allocateSlot() {
  if (!freeSlots.empty()) {
    const std::uint32_t i = freeSlots.back();
    freeSlots.pop_back();
    return i;
  }
  bodies.emplace_back();
  return std::uint32_t(bodies.size() - 1);
}

void HybridWorld::Impl::countPolicies(const Body& b, int sign) {
  if (b.def.policies.impact.enabled) impactBodies += std::size_t(sign);
  if (b.def.policies.regionOfInterest) roiBodies += std::size_t(sign);
}

void HybridWorld::Impl::releaseSlot(std::uint32_t index) {
  Body& b = bodies[index];
  countPolicies(b, -1);
  const std::uint32_t generation = b.generation + 1;
  b = Body{};
  b.generation = generation;
  freeSlots.push_back(index);
}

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

void HybridWorld::Impl::addStatic(std::unique_ptr<btCollisionShape> shape,
                                  std::unique_ptr<btTriangleMesh> mesh, const btTransform& pose,
                                  const Material& m, const pbd::Collider* collider) {
  detail::StaticGeometry g;
  if (collider) g.collider = particles.addCollider(*collider);  // may throw: nothing added yet
  btRigidBody::btRigidBodyConstructionInfo info(0.0f, nullptr, shape.get());
  info.m_startWorldTransform = pose;
  info.m_friction = m.friction;
  info.m_restitution = m.restitution;
  g.body = std::make_unique<btRigidBody>(info);
  g.body->setUserIndex(-1);
  g.shape = std::move(shape);
  g.mesh = std::move(mesh);
  world->addRigidBody(g.body.get());
  statics.push_back(std::move(g));
}

// The rigid-body response of a cluster to a linear impulse J and an angular impulse T about its
// centre of mass: dV = J/M, d omega = I^-1 T, each particle getting m_i (dV + d omega x r_i).
// Changes P by J and L by T exactly for an undeformed cluster (whose inertia is the template's).
void HybridWorld::Impl::applyParticleImpulse(Body& b, const Vec3& linear, const Vec3& angular) {
  const float m = particles.mass(b.group);
  const Vec3 c = particles.centerOfMass(b.group);
  const Eigen::Matrix3f r = b.pose.orientation.toRotationMatrix();
  const Eigen::Matrix3f inertia =
      r * b.cluster->massProperties.inertia.asDiagonal() * r.transpose();
  const Vec3 dOmega = inertia.ldlt().solve(angular);
  const Vec3 dV = linear / m;
  const std::span<const Vec3> x = particles.positions(b.group);
  const std::span<const float> masses = particles.masses(b.group);
  for (std::uint32_t i = 0; i < x.size(); ++i)
    particles.applyImpulse(b.group, i, masses[i] * (dV + dOmega.cross(x[i] - c)));
}

Vec3 HybridWorld::Impl::particleAngularVelocity(const Body& b) const {
  const Eigen::Matrix3f r = b.pose.orientation.toRotationMatrix();
  const Eigen::Matrix3f inertia =
      r * b.cluster->massProperties.inertia.asDiagonal() * r.transpose();
  return inertia.ldlt().solve(particles.angularMomentum(b.group));
}

// ---------------------------------------------------------------------------------------------
// Construction

HybridWorld::HybridWorld(const HybridSettings& settings) {
  validateSettings(settings);
  impl_ = std::make_unique<Impl>(settings);
}
HybridWorld::~HybridWorld() = default;
HybridWorld::HybridWorld(HybridWorld&&) noexcept = default;
HybridWorld& HybridWorld::operator=(HybridWorld&&) noexcept = default;

const HybridSettings& HybridWorld::settings() const {
  return impl_->settings;
}

// ---------------------------------------------------------------------------------------------
// Static geometry

StaticId HybridWorld::addStaticPlane(const Vec3& normal, float offset, const Material& m) {
  const float n = normal.norm();
  if (!finite(normal) || !(n > 1e-6f))
    fail("addStaticPlane: normal = (", normal.x(), ", ", normal.y(), ", ", normal.z(),
         ") must be finite and non-zero");
  if (!std::isfinite(offset)) fail("addStaticPlane: offset = ", offset, " must be finite");
  validateMaterial(m, "addStaticPlane: material");
  const Vec3 unit = normal / n;
  const pbd::Collider c = pbd::Collider::plane(unit, offset, particleMaterial(m));
  impl_->addStatic(std::make_unique<btStaticPlaneShape>(detail::bt(unit), offset), nullptr,
                   btTransform::getIdentity(), m, &c);
  return {std::uint32_t(impl_->statics.size() - 1)};
}

StaticId HybridWorld::addStaticBox(const Vec3& half, const Pose& pose, const Material& m) {
  if (!finite(half) || !(half.minCoeff() > 0.0f))
    fail("addStaticBox: half = (", half.x(), ", ", half.y(), ", ", half.z(),
         ") must be finite and > 0");
  validatePose(pose, "addStaticBox: pose");
  validateMaterial(m, "addStaticBox: material");
  const Pose unit{pose.position, pose.orientation.normalized()};
  const pbd::Collider c = pbd::Collider::box(half, unit, particleMaterial(m));
  impl_->addStatic(std::make_unique<btBoxShape>(detail::bt(half)), nullptr,
                   btTransform(detail::bt(unit.orientation), detail::bt(unit.position)), m, &c);
  return {std::uint32_t(impl_->statics.size() - 1)};
}

StaticId HybridWorld::addStaticMesh(std::span<const Vec3> vertices,
                                    std::span<const std::array<std::uint32_t, 3>> triangles,
                                    const Material& m) {
  if (triangles.empty()) fail("addStaticMesh: triangles is empty");
  for (std::size_t i = 0; i < vertices.size(); ++i)
    if (!finite(vertices[i])) fail("addStaticMesh: vertices[", i, "] is not finite");
  for (std::size_t i = 0; i < triangles.size(); ++i)
    for (std::uint32_t k : triangles[i])
      if (k >= vertices.size())
        fail("addStaticMesh: triangles[", i, "] index ", k, " >= vertex count ", vertices.size());
  validateMaterial(m, "addStaticMesh: material");
  auto mesh = std::make_unique<btTriangleMesh>();
  for (const auto& t : triangles)
    mesh->addTriangle(detail::bt(vertices[t[0]]), detail::bt(vertices[t[1]]),
                      detail::bt(vertices[t[2]]));
  auto shape = std::make_unique<btBvhTriangleMeshShape>(mesh.get(), true);
  // The particle side: the particle world's BVH mesh collider (throws on degenerate triangles
  // before anything is added).
  const pbd::Collider c = pbd::Collider::triangleMesh(
      pbd::TriangleMeshShape::create({vertices.begin(), vertices.end()},
                                     {triangles.begin(), triangles.end()}),
      Pose{}, particleMaterial(m));
  impl_->addStatic(std::move(shape), std::move(mesh), btTransform::getIdentity(), m, &c);
  return {std::uint32_t(impl_->statics.size() - 1)};
}

// ---------------------------------------------------------------------------------------------
// Bodies

BodyId HybridWorld::createBody(const BodyDef& def) {
  Impl& w = *impl_;
  // Validation first: nothing changes until everything that can throw has run.
  bridge::validate(def.shape);
  if (!std::isfinite(def.mass) || !(def.mass > 0.0f))
    fail("BodyDef.mass = ", def.mass, " must be finite and > 0");
  validateMaterial(def.material, "BodyDef.material");
  validatePose(def.pose, "BodyDef.pose");
  if (!finite(def.linearVelocity)) fail("BodyDef.linearVelocity must be finite");
  if (!finite(def.angularVelocity)) fail("BodyDef.angularVelocity must be finite");
  const Policies& p = def.policies;
  if (p.impact.enabled && (!std::isfinite(p.impact.threshold) || !(p.impact.threshold > 0.0f)))
    fail("BodyDef.policies.impact.threshold = ", p.impact.threshold, " must be finite and > 0");
  if (p.rest.enabled) {
    if (!(p.rest.residual > 0.0f))
      fail("BodyDef.policies.rest.residual = ", p.rest.residual, " must be > 0");
    if (!(p.rest.strainRate > 0.0f))
      fail("BodyDef.policies.rest.strainRate = ", p.rest.strainRate, " must be > 0");
    if (!(p.rest.speed > 0.0f))
      fail("BodyDef.policies.rest.speed = ", p.rest.speed, " must be > 0");
    if (p.rest.frames < 1) fail("BodyDef.policies.rest.frames = ", p.rest.frames, " must be >= 1");
  }
  if (p.fracture.enabled && !def.cluster.breakable && !def.clusterTemplate)
    fail("BodyDef.policies.fracture is enabled but BodyDef.cluster.breakable is false");

  bridge::BulletShape shape = bridge::makeBulletShape(def.shape);
  btVector3 inertia(0, 0, 0);
  shape.get()->calculateLocalInertia(def.mass, inertia);
  const Vec3 localInertia = fromBt(inertia);

  std::shared_ptr<const bridge::ClusterTemplate> cluster = def.clusterTemplate;
  if (cluster) {
    const bridge::MassProperties& mp = cluster->massProperties;
    if (std::fabs(mp.mass - def.mass) > 1e-5f * def.mass ||
        !((mp.inertia - localInertia).norm() <= 1e-4f * localInertia.norm()))
      fail("BodyDef.clusterTemplate has mass ", mp.mass, " and inertia (", mp.inertia.x(), ", ",
           mp.inertia.y(), ", ", mp.inertia.z(), "); the body has mass ", def.mass,
           " and Bullet inertia (", localInertia.x(), ", ", localInertia.y(), ", ",
           localInertia.z(), ")");
  } else {
    cluster = w.clusterFor(def, localInertia);
  }

  const Pose pose{def.pose.position, def.pose.orientation.normalized()};
  pbd::GroupHandle group;
  if (def.representation == Representation::Particles) {
    bridge::RigidState s;
    s.mass = def.mass;
    s.inertia = localInertia;
    s.position = pose.position;
    s.orientation = pose.orientation;
    s.linearVelocity = def.linearVelocity;
    s.angularVelocity = def.angularVelocity;
    group = w.particles.addGroup(bridge::rigidToCluster(*cluster, s));
    w.layoutChanged = true;
  }

  // Commit: from here on nothing throws. The btRigidBody is built exactly as a plain Bullet
  // program builds one (construction info, then velocities, then addRigidBody).
  const std::uint32_t index = w.allocateSlot();
  Body& b = w.bodies[index];
  b.alive = true;
  b.rep = def.representation;
  b.group = group;
  b.pose = pose;
  b.shape = std::move(shape);
  b.cluster = std::move(cluster);
  b.localInertia = localInertia;
  b.def = def;
  b.def.pose = pose;
  b.lastFinite = pose;
  btRigidBody::btRigidBodyConstructionInfo info(def.mass, nullptr, b.shape.get(), inertia);
  // The orientation as given (Bullet's setRotation divides by its norm), as a plain program
  // would pass it.
  info.m_startWorldTransform =
      btTransform(detail::bt(def.pose.orientation), detail::bt(pose.position));
  info.m_friction = def.material.friction;
  info.m_restitution = def.material.restitution;
  b.rigid = std::make_unique<btRigidBody>(info);
  b.rigid->setLinearVelocity(detail::bt(def.linearVelocity));
  b.rigid->setAngularVelocity(detail::bt(def.angularVelocity));
  b.rigid->setUserIndex(int(index));
  w.countPolicies(b, +1);
  if (b.rep == Representation::Rigid)
    w.world->addRigidBody(b.rigid.get());
  else
    w.insertParticleBody(index);
  ++w.liveBodies;
  return w.idOf(index);
}

void HybridWorld::destroyBody(BodyId id) {
  Impl& w = *impl_;
  const std::uint32_t index = w.indexOf(id);
  Body& b = w.bodies[index];
  w.layoutChanged = true;
  if (b.proxy.isSet()) w.removeProxy(b);
  for (detail::Rope& r : w.ropes) {
    if (r.startBody == index) r.startBody = kNone;
    if (r.endBody == index) r.endBody = kNone;
  }
  if (b.rep == Representation::Rigid) {
    if (!b.quarantined) w.world->removeRigidBody(b.rigid.get());
  } else {
    w.particles.removeGroup(b.group);
    w.eraseParticleBody(index);
  }
  // Queued commands of the body are dropped when the queues are read (the slot's generation
  // changes; a reused slot starts with no pending flags).
  std::erase(w.pendingSwitches, index);
  std::erase(w.pendingFractures, index);
  w.releaseSlot(index);
  --w.liveBodies;
}

bool HybridWorld::contains(BodyId id) const {
  return id.index < impl_->bodies.size() && impl_->bodies[id.index].alive &&
         impl_->bodies[id.index].generation == id.generation;
}

std::vector<BodyId> HybridWorld::bodies() const {
  std::vector<BodyId> out;
  out.reserve(impl_->liveBodies);
  for (std::uint32_t i = 0; i < impl_->bodies.size(); ++i)
    if (impl_->bodies[i].alive) out.push_back(impl_->idOf(i));
  return out;
}

std::size_t HybridWorld::bodyCount() const {
  return impl_->liveBodies;
}

void HybridWorld::requestSwitch(BodyId id, Representation to) {
  Impl& w = *impl_;
  const std::uint32_t index = w.indexOf(id);
  const Body& b = w.bodies[index];
  if (to == Representation::Particles && b.ropePins > 0)
    fail("requestSwitch: body (index ", index, ") has ", b.ropePins,
         " rope pins; a pinned body must stay rigid");
  if (to == Representation::Particles && !b.cluster)
    fail("requestSwitch: body (index ", index, ") has no cluster template (a flat fragment)");
  w.queueSwitch(index, to, SwitchCause::Request);
}

void HybridWorld::setRegionsOfInterest(std::span<const Aabb> boxes,
                                       std::span<const Vec3> sphereCentres,
                                       std::span<const float> sphereRadii) {
  if (sphereCentres.size() != sphereRadii.size())
    fail("setRegionsOfInterest: ", sphereCentres.size(), " sphere centres but ", sphereRadii.size(),
         " radii");
  for (std::size_t i = 0; i < boxes.size(); ++i)
    if (!finite(boxes[i].min) || !finite(boxes[i].max) || boxes[i].empty())
      fail("setRegionsOfInterest: boxes[", i, "] is empty or not finite");
  for (std::size_t i = 0; i < sphereCentres.size(); ++i)
    if (!finite(sphereCentres[i]) || !std::isfinite(sphereRadii[i]) || !(sphereRadii[i] > 0.0f))
      fail("setRegionsOfInterest: sphere ", i, " (radius ", sphereRadii[i],
           ") must be finite with a radius > 0");
  impl_->roiBoxes.assign(boxes.begin(), boxes.end());
  impl_->roiCentres.assign(sphereCentres.begin(), sphereCentres.end());
  impl_->roiRadii.assign(sphereRadii.begin(), sphereRadii.end());
}

// ---------------------------------------------------------------------------------------------
// Queries

Representation HybridWorld::representation(BodyId id) const {
  return impl_->body(id).rep;
}

bool HybridWorld::switchPending(BodyId id) const {
  return impl_->body(id).pending;
}

Pose HybridWorld::transform(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return b.pose;
  const btTransform& t = b.rigid->getWorldTransform();
  return {fromBt(t.getOrigin()), detail::fromBt(t.getRotation())};
}

Vec3 HybridWorld::centerOfMass(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return impl_->particles.centerOfMass(b.group);
  return fromBt(b.rigid->getCenterOfMassPosition());
}

Vec3 HybridWorld::linearVelocity(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles)
    return impl_->particles.linearMomentum(b.group) / impl_->particles.mass(b.group);
  return fromBt(b.rigid->getLinearVelocity());
}

Vec3 HybridWorld::angularVelocity(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return impl_->particleAngularVelocity(b);
  return fromBt(b.rigid->getAngularVelocity());
}

float HybridWorld::mass(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return impl_->particles.mass(b.group);
  return 1.0f / b.rigid->getInvMass();
}

Vec3 HybridWorld::linearMomentum(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return impl_->particles.linearMomentum(b.group);
  return fromBt(b.rigid->getLinearVelocity()) / b.rigid->getInvMass();
}

Vec3 HybridWorld::angularMomentum(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return impl_->particles.angularMomentum(b.group);
  const btMatrix3x3& invI = b.rigid->getInvInertiaTensorWorld();
  return fromBt(invI.inverse() * b.rigid->getAngularVelocity());
}

float HybridWorld::kineticEnergy(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return impl_->particles.kineticEnergy(b.group);
  const Vec3 v = fromBt(b.rigid->getLinearVelocity());
  const Vec3 omega = fromBt(b.rigid->getAngularVelocity());
  return 0.5f * v.squaredNorm() / b.rigid->getInvMass() + 0.5f * omega.dot(angularMomentum(id));
}

Aabb HybridWorld::bounds(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Particles) return impl_->particles.bounds(b.group);
  btVector3 lo, hi;
  b.rigid->getAabb(lo, hi);
  return {fromBt(lo), fromBt(hi)};
}

std::shared_ptr<const bridge::ClusterTemplate> HybridWorld::clusterTemplate(BodyId id) const {
  return impl_->body(id).cluster;
}

pbd::GroupHandle HybridWorld::particleGroup(BodyId id) const {
  return impl_->body(id).group;
}

std::span<const Vec3> HybridWorld::particlePositions(BodyId id) const {
  const Body& b = impl_->body(id);
  if (b.rep == Representation::Rigid) return {};
  return impl_->particles.positions(b.group);
}

// ---------------------------------------------------------------------------------------------
// Actions

void HybridWorld::applyImpulse(BodyId id, const Vec3& impulse, const Vec3& worldPoint) {
  Body& b = impl_->body(id);
  if (!finite(impulse) || !finite(worldPoint))
    fail("applyImpulse: impulse and worldPoint must be finite");
  if (b.rep == Representation::Rigid) {
    b.rigid->applyImpulse(detail::bt(impulse),
                          detail::bt(worldPoint) - b.rigid->getCenterOfMassPosition());
    b.rigid->activate(true);
    return;
  }
  impl_->applyParticleImpulse(b, impulse,
                              (worldPoint - impl_->particles.centerOfMass(b.group)).cross(impulse));
}

void HybridWorld::applyForce(BodyId id, const Vec3& force, const Vec3& worldPoint) {
  Body& b = impl_->body(id);
  if (!finite(force) || !finite(worldPoint))
    fail("applyForce: force and worldPoint must be finite");
  b.force += force;
  impl_->anyForce = true;
  b.torque += (worldPoint - centerOfMass(id)).cross(force);
}

void HybridWorld::setVelocity(BodyId id, const Vec3& linear, const Vec3& angular) {
  Body& b = impl_->body(id);
  if (!finite(linear) || !finite(angular)) fail("setVelocity: velocities must be finite");
  if (b.rep == Representation::Rigid) {
    if (b.quarantined) {
      // Lifts a quarantine: back into the Bullet world at its restored pose.
      b.quarantined = false;
      impl_->world->addRigidBody(b.rigid.get());
    }
    b.rigid->setLinearVelocity(detail::bt(linear));
    b.rigid->setAngularVelocity(detail::bt(angular));
    b.rigid->activate(true);
    return;
  }
  pbd::ParticleWorld& pw = impl_->particles;
  const Vec3 c = pw.centerOfMass(b.group);
  const std::span<const Vec3> x = pw.positions(b.group);
  std::vector<Vec3> v(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) v[i] = linear + angular.cross(x[i] - c);
  pw.setVelocities(b.group, v);
}

std::uint64_t HybridWorld::stateHash() const {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&h](float f) {
    h ^= std::bit_cast<std::uint32_t>(f);
    h *= 1099511628211ull;
  };
  auto mixV = [&](const Vec3& v) {
    mix(v.x());
    mix(v.y());
    mix(v.z());
  };
  const Impl& w = *impl_;
  for (std::uint32_t i = 0; i < w.bodies.size(); ++i) {
    const Body& b = w.bodies[i];
    if (!b.alive) continue;
    h ^= i + (std::uint64_t(b.rep) << 32);
    h *= 1099511628211ull;
    if (b.rep == Representation::Rigid) {
      const btTransform& t = b.rigid->getWorldTransform();
      mixV(fromBt(t.getOrigin()));
      const btQuaternion q = t.getRotation();
      mix(q.x());
      mix(q.y());
      mix(q.z());
      mix(q.w());
      mixV(fromBt(b.rigid->getLinearVelocity()));
      mixV(fromBt(b.rigid->getAngularVelocity()));
    } else {
      for (const Vec3& x : w.particles.positions(b.group)) mixV(x);
      for (const Vec3& v : w.particles.velocities(b.group)) mixV(v);
    }
  }
  for (const detail::Rope& r : w.ropes) {
    for (const Vec3& x : w.particles.positions(r.group)) mixV(x);
    for (const Vec3& v : w.particles.velocities(r.group)) mixV(v);
  }
  return h;
}

const pbd::ParticleWorld& HybridWorld::particleWorld() const {
  return impl_->particles;
}

btRigidBody* HybridWorld::bulletBody(BodyId id) {
  return impl_->body(id).rigid.get();
}

btDiscreteDynamicsWorld* HybridWorld::bulletWorld() {
  return impl_->world.get();
}

const HybridStepReport& HybridWorld::lastReport() const {
  return impl_->report;
}

std::uint64_t HybridWorld::stepCount() const {
  return impl_->steps;
}

}  // namespace chimera
