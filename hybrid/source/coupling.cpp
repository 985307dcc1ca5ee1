// Two-way coupling: rigid proxies of Bullet bodies in the particle world (PHYSICS.md 5) and
// ropes pinned to rigid bodies. A proxy is a one-step snapshot of a Bullet body; the particle
// step pushes it through contacts with its generalised inverse mass, and the impulses it
// received go back onto the Bullet body (stage 5).
#include "world_impl.h"

#include <LinearMath/btConvexHullComputer.h>

#include <cmath>

namespace chimera {

using detail::Body;
using detail::fail;
using detail::fromBt;
using detail::kNone;
using detail::particleMaterial;

namespace {

// The rotation taking local Y (the particle world's capsule, cylinder and cone axis) to `axis`.
Quat axisRotation(int axis) {
  if (axis == 0) return Quat(Eigen::AngleAxisf(-0.5f * float(M_PI), Vec3::UnitZ()));
  if (axis == 2) return Quat(Eigen::AngleAxisf(0.5f * float(M_PI), Vec3::UnitX()));
  return Quat::Identity();
}

// Face planes (outward normal, offset) of the convex hull of `points`, pushed out by `margin`.
std::vector<Eigen::Vector4f> hullPlanes(const std::vector<Vec3>& points, float margin) {
  btConvexHullComputer hull;
  std::vector<float> coords;
  coords.reserve(3 * points.size());
  Vec3 centroid = Vec3::Zero();
  for (const Vec3& p : points) {
    coords.insert(coords.end(), {p.x(), p.y(), p.z()});
    centroid += p;
  }
  centroid /= float(points.size());
  hull.compute(coords.data(), int(3 * sizeof(float)), int(points.size()), 0.0f, 0.0f);
  std::vector<Eigen::Vector4f> planes;
  for (int f = 0; f < hull.faces.size(); ++f) {
    const btConvexHullComputer::Edge* first = &hull.edges[hull.faces[f]];
    const Vec3 a = fromBt(hull.vertices[first->getSourceVertex()]);
    // The largest cross product over the face's fan: robust to nearly collinear vertices.
    Vec3 n = Vec3::Zero();
    for (const btConvexHullComputer::Edge* e = first->getNextEdgeOfFace(); e != first;
         e = e->getNextEdgeOfFace()) {
      const Vec3 b = fromBt(hull.vertices[e->getSourceVertex()]);
      const Vec3 c = fromBt(hull.vertices[e->getTargetVertex()]);
      const Vec3 cand = (b - a).cross(c - a);
      if (cand.squaredNorm() > n.squaredNorm()) n = cand;
    }
    if (!(n.norm() > 1e-12f)) continue;
    n.normalize();
    if (n.dot(centroid - a) > 0.0f) n = -n;  // outward
    planes.emplace_back(n.x(), n.y(), n.z(), n.dot(a) + margin);
  }
  return planes;
}

// The particle-world colliders of a shape placed at `pose` in the body frame.
void appendColliders(const bridge::ShapeDesc& s, const Pose& pose, const pbd::Material& m,
                     std::vector<pbd::Collider>& out) {
  const Pose axisPose{pose.position, pose.orientation * axisRotation(s.axis)};
  switch (s.type) {
    case bridge::ShapeType::Box:
      out.push_back(pbd::Collider::box(s.halfExtents, pose, m));
      break;
    case bridge::ShapeType::Sphere:
      out.push_back(pbd::Collider::sphere(s.radius, pose.position, m));
      break;
    case bridge::ShapeType::Capsule:
      out.push_back(pbd::Collider::capsule(s.radius, s.halfHeight, axisPose, m));
      break;
    case bridge::ShapeType::Cylinder:
      out.push_back(pbd::Collider::cylinder(s.radius, s.halfHeight, axisPose, m));
      break;
    case bridge::ShapeType::Cone:
      // Bullet's cone surface lies `margin` outside its core geometry.
      out.push_back(pbd::Collider::cone(s.radius + s.margin, s.halfHeight + s.margin, axisPose, m));
      break;
    case bridge::ShapeType::ConvexHull: {
      std::vector<Eigen::Vector4f> planes = hullPlanes(s.points, s.margin);
      if (planes.size() >= 4) out.push_back(pbd::Collider::convexHull(std::move(planes), pose, m));
      break;
    }
    case bridge::ShapeType::Compound:
      for (const bridge::ShapeChild& c : s.children)
        appendColliders(c.shape,
                        {pose.position + pose.orientation * c.pose.position,
                         pose.orientation * c.pose.orientation},
                        m, out);
      break;
    case bridge::ShapeType::TriangleMesh:
      // A closed mesh body: the particle world's mesh collider, signed by the nearest face.
      // Built once per body (ensureProxy caches the colliders).
      out.push_back(pbd::Collider::triangleMesh(
          pbd::TriangleMeshShape::create(s.points, s.triangles), pose, m));
      break;
  }
}

}  // namespace

void HybridWorld::Impl::removeProxy(Body& b) {
  if (b.proxy.isSet()) {
    --proxyCount;
    try {
      particles.removeRigidProxy(b.proxy);
    } catch (const Error&) {
      // Already gone with the world's bookkeeping: nothing to undo.
    }
  }
  b.proxy = {};
  b.proxyIdle = 0;
  b.proxyUsed = false;
  b.proxyParked = false;
  b.proxyMassScale = 1.0f;
}

void HybridWorld::Impl::parkProxy(Body& b) {
  // Far away and at rest: no particle reaches it, and it is reused (refreshed) without any
  // allocation when particles come near the body again.
  const Pose far{Vec3::Constant(detail::kParkDistance), Quat::Identity()};
  try {
    particles.setRigidProxyState(b.proxy, far, Vec3::Zero(), Vec3::Zero());
  } catch (const Error&) {
    removeProxy(b);
    return;
  }
  b.proxyParked = true;
  b.proxyIdle = 0;
  b.proxyUsed = false;
}

pbd::ProxyHandle HybridWorld::Impl::ensureProxy(Body& b) {
  if (b.proxy.isSet()) return b.proxy;
  if (!b.proxyShapesBuilt) {
    appendColliders(b.def.shape, Pose{}, particleMaterial(b.def.material), b.proxyShapes);
    b.proxyShapesBuilt = true;
  }
  if (b.proxyShapes.empty()) return {};
  pbd::RigidProxyDef def;
  def.shapes = b.proxyShapes;
  def.mass = 1.0f / b.rigid->getInvMass();
  def.inertia = b.localInertia;
  const btTransform& t = b.rigid->getWorldTransform();
  def.pose = {fromBt(t.getOrigin()), detail::fromBt(t.getRotation())};
  def.linearVelocity = fromBt(b.rigid->getLinearVelocity());
  def.angularVelocity = fromBt(b.rigid->getAngularVelocity());
  def.material = particleMaterial(b.def.material);
  try {
    b.proxy = particles.addRigidProxy(def);
    ++proxyCount;
  } catch (const Error&) {
    b.proxy = {};
  }
  b.proxyIdle = 0;
  return b.proxy;
}

void HybridWorld::Impl::refreshProxy(Body& b, float dt) {
  // Bullet has just moved the body by x += v dt with its new velocities: the proxy starts the
  // particle step where the body started Bullet's step, so both sweep the same path.
  const btTransform& t = b.rigid->getWorldTransform();
  const Vec3 v = fromBt(b.rigid->getLinearVelocity());
  const Vec3 omega = fromBt(b.rigid->getAngularVelocity());
  Pose start{fromBt(t.getOrigin()) - dt * v, detail::fromBt(t.getRotation())};
  const float angle = omega.norm() * dt;
  if (angle > 0.0f)
    start.orientation =
        (Quat(Eigen::AngleAxisf(-angle, omega.normalized())) * start.orientation).normalized();
  try {
    particles.setRigidProxyState(b.proxy, start, v, omega);
  } catch (const Error&) {
    // A non-finite Bullet body: leave the proxy where it was (the particles see it frozen).
  }
}

// ---------------------------------------------------------------------------------------------
// Ropes

RopeId HybridWorld::createRope(const RopeDef& def) {
  Impl& w = *impl_;
  if (def.points.size() < 2) fail("RopeDef.points has ", def.points.size(), " points; need >= 2");
  for (std::size_t i = 0; i < def.points.size(); ++i)
    if (!def.points[i].allFinite()) fail("RopeDef.points[", i, "] is not finite");
  if (!std::isfinite(def.mass) || !(def.mass > 0.0f))
    fail("RopeDef.mass = ", def.mass, " must be finite and > 0");
  if (!std::isfinite(def.radius) || !(def.radius > 0.0f))
    fail("RopeDef.radius = ", def.radius, " must be finite and > 0");
  if (!std::isfinite(def.compliance) || def.compliance < 0.0f)
    fail("RopeDef.compliance = ", def.compliance, " must be finite and >= 0");
  std::uint32_t ends[2] = {kNone, kNone};
  const BodyId ids[2] = {def.startBody, def.endBody};
  for (int k = 0; k < 2; ++k) {
    if (!ids[k].isSet()) continue;
    ends[k] = w.indexOf(ids[k]);
    if (w.bodies[ends[k]].rep != Representation::Rigid)
      fail("RopeDef: body (index ", ends[k], ") must be rigid to be pinned");
  }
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
  const pbd::GroupHandle group = w.particles.addGroup(g);
  w.layoutChanged = true;
  const std::uint32_t particleOf[2] = {0, std::uint32_t(def.points.size() - 1)};
  const Vec3 locals[2] = {def.startLocal, def.endLocal};
  try {
    for (int k = 0; k < 2; ++k) {
      if (ends[k] == kNone) continue;
      Body& b = w.bodies[ends[k]];
      if (!w.ensureProxy(b).isSet()) fail("RopeDef: body (index ", ends[k], ") has no proxy shape");
      w.particles.attachToProxy(group, particleOf[k], b.proxy, locals[k], 0.0f);
    }
  } catch (...) {
    w.particles.removeGroup(group);
    throw;
  }
  for (int k = 0; k < 2; ++k)
    if (ends[k] != kNone) ++w.bodies[ends[k]].ropePins;
  w.ropes.push_back({group, ends[0], ends[1]});
  return {std::uint32_t(w.ropes.size() - 1)};
}

std::span<const Vec3> HybridWorld::ropePositions(RopeId id) const {
  if (id.index >= impl_->ropes.size()) fail("RopeId (index ", id.index, ") is unknown");
  return impl_->particles.positions(impl_->ropes[id.index].group);
}

}  // namespace chimera
