// Static geometry: planes, boxes, triangle meshes (a Bullet static body + a particle collider).
#include "world_impl.h"

#include <cmath>

namespace chimera {

using detail::fail;
using detail::finite;
using detail::particleMaterial;
using detail::validateMaterial;
using detail::validatePose;

StaticId HybridWorld::Impl::addStatic(std::unique_ptr<btCollisionShape> shape,
                                      std::unique_ptr<btTriangleMesh> mesh, const btTransform& pose,
                                      const Material& m, const pbd::Collider* collider,
                                      const CollisionFilter& filter, bool sensor) {
  detail::StaticGeometry g;
  g.filter = filter;
  g.sensor = sensor;
  if (collider) {
    pbd::Collider c = *collider;
    c.filter = filter;
    c.sensor = sensor;
    g.collider = particles.addCollider(c);  // may throw: nothing added yet
  }
  btRigidBody::btRigidBodyConstructionInfo info(0.0f, nullptr, shape.get());
  info.m_startWorldTransform = pose;
  info.m_friction = m.friction;
  info.m_restitution = m.restitution;
  g.body = std::make_unique<btRigidBody>(info);
  g.body->setUserIndex(-1);
  if (sensor)
    g.body->setCollisionFlags(g.body->getCollisionFlags() |
                              btCollisionObject::CF_NO_CONTACT_RESPONSE);
  g.shape = std::move(shape);
  g.mesh = std::move(mesh);
  detail::addToBullet(*world, *g.body, filter);
  const StaticId id = staticSlots.acquire();
  if (id.index == statics.size()) statics.emplace_back();
  statics[id.index] = std::move(g);
  statics[id.index].body->setUserIndex2(int(id.index));  // the spatial queries' StaticId
  // Contact events map the particle world's colliders back to their static geometry.
  const pbd::ColliderHandle ch = statics[id.index].collider;
  if (ch.isSet()) {
    if (colliderStatic.size() <= ch.index) colliderStatic.resize(ch.index + 1, detail::kNone);
    colliderStatic[ch.index] = id.index;
  }
  return id;
}

void HybridWorld::removeStatic(StaticId id) {
  Impl& w = *impl_;
  detail::StaticGeometry& g = w.statics[w.staticSlots.require(id, "StaticId")];
  w.forgetContacts(detail::kNone, id.index);  // its pairs end without an event
  if (g.collider.isSet()) w.colliderStatic[g.collider.index] = detail::kNone;
  w.world->removeRigidBody(g.body.get());
  if (g.collider.isSet()) w.particles.removeCollider(g.collider);
  g = detail::StaticGeometry{};
  w.staticSlots.release(id.index);
}

StaticId HybridWorld::addStaticPlane(const Vec3& normal, float offset, const Material& m,
                                     const CollisionFilter& filter, bool sensor) {
  const float n = normal.norm();
  if (!finite(normal) || !(n > 1e-6f))
    fail("addStaticPlane: normal = (", normal.x(), ", ", normal.y(), ", ", normal.z(),
         ") must be finite and non-zero");
  if (!std::isfinite(offset)) fail("addStaticPlane: offset = ", offset, " must be finite");
  validateMaterial(m, "addStaticPlane: material");
  validateStaticPlaneLimits(normal, offset);
  const Vec3 unit = normal / n;
  const pbd::Collider c = pbd::Collider::plane(unit, offset, particleMaterial(m));
  const StaticId id =
      impl_->addStatic(std::make_unique<btStaticPlaneShape>(detail::bt(unit), offset), nullptr,
                       btTransform::getIdentity(), m, &c, filter, sensor);
  detail::StaticGeometry& g = impl_->statics[id.index];
  g.kind = 0;
  g.normal = normal;
  g.offset = offset;
  g.material = m;
  return id;
}

StaticId HybridWorld::addStaticBox(const Vec3& half, const Pose& pose, const Material& m,
                                   const CollisionFilter& filter, bool sensor) {
  if (!finite(half) || !(half.minCoeff() > 0.0f))
    fail("addStaticBox: half = (", half.x(), ", ", half.y(), ", ", half.z(),
         ") must be finite and > 0");
  validatePose(pose, "addStaticBox: pose");
  validateStaticBoxLimits(half, pose);
  validateMaterial(m, "addStaticBox: material");
  const Pose unit{pose.position, pose.orientation.normalized()};
  const pbd::Collider c = pbd::Collider::box(half, unit, particleMaterial(m));
  const StaticId id = impl_->addStatic(
      std::make_unique<btBoxShape>(detail::bt(half)), nullptr,
      btTransform(detail::bt(unit.orientation), detail::bt(unit.position)), m, &c, filter, sensor);
  detail::StaticGeometry& g = impl_->statics[id.index];
  g.kind = 1;
  g.half = half;
  g.pose = pose;
  g.material = m;
  return id;
}

StaticId HybridWorld::addStaticMesh(std::span<const Vec3> vertices,
                                    std::span<const std::array<std::uint32_t, 3>> triangles,
                                    const Material& m, const CollisionFilter& filter, bool sensor) {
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
  const StaticId id = impl_->addStatic(std::move(shape), std::move(mesh),
                                       btTransform::getIdentity(), m, &c, filter, sensor);
  detail::StaticGeometry& g = impl_->statics[id.index];
  g.kind = 2;
  g.vertices.assign(vertices.begin(), vertices.end());
  g.triangles.assign(triangles.begin(), triangles.end());
  g.material = m;
  return id;
}

}  // namespace chimera
