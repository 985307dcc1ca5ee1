// Two-way coupling (stages 3, 5): rigid proxies, support and shock propagation, write-back.
#include "world_impl.h"

#include <LinearMath/btConvexHullComputer.h>
#include <algorithm>
#include <cmath>

namespace chimera {

using detail::Body;
using detail::fromBt;
using detail::inflate;
using detail::overlap;
using detail::particleMaterial;

namespace {

// The body's world inertia tensor R I_b R^T (Bullet's local inertia in its current pose).
Eigen::Matrix3f worldInertia(const Body& b) {
  const Eigen::Matrix3f r = detail::fromBt(b.rigid.body->getOrientation()).toRotationMatrix();
  return r * b.rigid.localInertia.asDiagonal() * r.transpose();
}

float maxSpeed(std::span<const Vec3> v) {
  float s = 0.0f;
  for (const Vec3& u : v) s = std::max(s, u.squaredNorm());
  return std::sqrt(s);
}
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
        appendColliders(c.shape, bridge::childPose(pose, c), m, out);
      break;
    case bridge::ShapeType::TriangleMesh:
      // A closed mesh body: the particle world's mesh collider, signed by the nearest face.
      // Built once per body (ensureProxy caches the colliders).
      out.push_back(pbd::Collider::triangleMesh(
          pbd::TriangleMeshShape::create(s.points, s.triangles), pose, m));
      break;
  }
}

// Climbs the stacks of Bullet's world: for a contact (within `slop`) of two of our bodies whose
// normal points along `up` (within 60 degrees), `climb(top, under)` is offered the pair, with top
// a dynamic body (user indices); it returns true when it took it. Passes repeat until none takes
// a pair, so a stack of any height is climbed, one level at least per pass.
template <class Climb>
void climbStacks(btDispatcher& dispatcher, float slop, const Vec3& up, Climb&& climb) {
  const int n = dispatcher.getNumManifolds();
  for (bool changed = true; changed;) {
    changed = false;
    for (int m = 0; m < n; ++m) {
      const btPersistentManifold* mf = dispatcher.getManifoldByIndexInternal(m);
      const btCollisionObject* a = mf->getBody0();
      const btCollisionObject* b = mf->getBody1();
      if (a->getUserIndex() < 0 || b->getUserIndex() < 0) continue;
      if (!a->hasContactResponse() || !b->hasContactResponse()) continue;  // sensors
      for (int c = 0; c < mf->getNumContacts(); ++c) {
        const btManifoldPoint& cp = mf->getContactPoint(c);
        if (cp.getDistance() > slop) continue;
        const float along = up.dot(fromBt(cp.m_normalWorldOnB));  // from b toward a
        const btCollisionObject* top = along > 0.5f ? a : along < -0.5f ? b : nullptr;
        if (top == nullptr || top->isStaticOrKinematicObject()) continue;
        const btCollisionObject* under = top == a ? b : a;
        if (climb(std::uint32_t(top->getUserIndex()), std::uint32_t(under->getUserIndex()))) {
          changed = true;
          break;
        }
      }
    }
  }
}

}  // namespace

void HybridWorld::Impl::removeProxy(Body& b) {
  if (b.proxy.handle.isSet()) {
    --proxyCount;
    try {
      particles.removeRigidProxy(b.proxy.handle);
    } catch (const Error&) {
      // Already gone with the world's bookkeeping: nothing to undo.
    }
  }
  b.proxy.handle = {};
  b.proxy.idle = 0;
  b.proxy.used = false;
  b.proxy.parked = false;
  b.proxy.massScale = 1.0f;
}

void HybridWorld::Impl::parkProxy(Body& b) {
  // Far away and at rest: no particle reaches it, and it is reused (refreshed) without any
  // allocation when particles come near the body again.
  const Pose far{Vec3::Constant(detail::kParkDistance), Quat::Identity()};
  try {
    particles.setRigidProxyState(b.proxy.handle, far, Vec3::Zero(), Vec3::Zero());
  } catch (const Error&) {
    removeProxy(b);
    return;
  }
  b.proxy.parked = true;
  b.proxy.idle = 0;
  b.proxy.used = false;
}

// How deep (m) the deepest particle of another body lies in `shape` placed at `pose` (0 when
// none touches it): the particles of every particle body but `self`'s group, rope and debris
// group whose bounds meet `box`. Used by fracture().
float HybridWorld::Impl::deepestCoveredParticle(const bridge::ShapeDesc& shape, const Pose& pose,
                                                const Aabb& box, pbd::GroupHandle self) const {
  std::vector<pbd::Collider> colliders;
  appendColliders(shape, pose, pbd::Material{}, colliders);
  float deepest = 0.0f;
  auto visit = [&](pbd::GroupHandle g) {
    if (!g.isSet() || g == self || !detail::overlap(box, particles.bounds(g))) return;
    const auto x = particles.positions(g);
    const auto r = particles.radii(g);
    for (std::size_t i = 0; i < x.size(); ++i)
      for (const pbd::Collider& c : colliders)
        deepest = std::max(deepest, r[i] - pbd::closestSurface(c, x[i]).distance);
  };
  for (std::uint32_t k : particleBodies) visit(bodies[k].particle.group);
  for (const detail::Rope& rope : ropes) visit(rope.group);
  for (const pbd::GroupHandle g : debrisGroups) visit(g);
  return deepest;
}

pbd::ProxyHandle HybridWorld::Impl::ensureProxy(Body& b) {
  if (b.proxy.handle.isSet()) return b.proxy.handle;
  if (!b.proxy.shapesBuilt) {
    appendColliders(b.def.shape, Pose{}, particleMaterial(b.def.material), b.proxy.shapes);
    b.proxy.shapesBuilt = true;
  }
  if (b.proxy.shapes.empty()) return {};
  pbd::RigidProxyDef def;
  def.shapes = b.proxy.shapes;
  def.mass = b.kinematic() ? 0.0f : 1.0f / b.rigid.body->getInvMass();  // 0: kinematic proxy
  def.inertia = b.rigid.localInertia;
  const btTransform& t = b.rigid.body->getWorldTransform();
  def.pose = {fromBt(t.getOrigin()), detail::fromBt(t.getRotation())};
  def.linearVelocity = fromBt(b.rigid.body->getLinearVelocity());
  def.angularVelocity = fromBt(b.rigid.body->getAngularVelocity());
  def.material = particleMaterial(b.def.material);
  def.filter = b.def.filter;
  def.owner = std::uint32_t(b.rigid.body->getUserIndex());  // the ignore list's key
  def.sensor = b.def.sensor;
  try {
    b.proxy.handle = particles.addRigidProxy(def);
    ++proxyCount;
  } catch (const Error&) {
    b.proxy.handle = {};
  }
  b.proxy.idle = 0;
  return b.proxy.handle;
}

void HybridWorld::Impl::refreshProxy(Body& b, float dt) {
  // Bullet has just moved the body by x += v dt with its new velocities: the proxy starts the
  // particle step where the body started Bullet's step, so both sweep the same path.
  const btTransform& t = b.rigid.body->getWorldTransform();
  const Vec3 v = fromBt(b.rigid.body->getLinearVelocity());
  const Vec3 omega = fromBt(b.rigid.body->getAngularVelocity());
  Pose start{fromBt(t.getOrigin()) - dt * v, detail::fromBt(t.getRotation())};
  const float angle = omega.norm() * dt;
  if (angle > 0.0f)
    start.orientation =
        (Quat(Eigen::AngleAxisf(-angle, omega.normalized())) * start.orientation).normalized();
  try {
    particles.setRigidProxyState(b.proxy.handle, start, v, omega);
  } catch (const Error&) {
    // A non-finite Bullet body: leave the proxy where it was (the particles see it frozen).
  }
}

// ---- 3. gather ------------------------------------------------------------------------------

void HybridWorld::Impl::stageGather() {
  proxied.clear();
  const float dt = settings.fixedDt;
  groupBounds.clear();
  for (std::uint32_t k : particleBodies) {
    const pbd::GroupHandle g = bodies[k].particle.group;
    groupBounds.push_back(inflate(particles.bounds(g), maxSpeed(particles.velocities(g)) * dt +
                                                           settings.particles.contactMargin));
  }
  groupMass.clear();
  groupCentre.clear();
  for (std::uint32_t k : particleBodies) {
    groupMass.push_back(bodies[k].def.mass);
    groupCentre.push_back(particles.centerOfMass(bodies[k].particle.group));
  }
  for (const detail::Rope& r : ropes) {
    if (!r.group.isSet()) continue;
    groupMass.push_back(particles.mass(r.group));
    groupCentre.push_back(particles.centerOfMass(r.group));
  }
  for (const pbd::GroupHandle d : debrisGroups) {
    groupMass.push_back(particles.mass(d));
    groupCentre.push_back(particles.centerOfMass(d));
  }
  const float g = settings.gravity.norm();
  const Vec3 up = g > 0.0f ? Vec3(-settings.gravity / g) : Vec3::Zero();
  for (const detail::Rope& r : ropes)
    if (r.group.isSet())
      groupBounds.push_back(
          inflate(particles.bounds(r.group),
                  maxSpeed(particles.velocities(r.group)) * dt + settings.particles.contactMargin));
  for (const pbd::GroupHandle d : debrisGroups)
    groupBounds.push_back(inflate(particles.bounds(d), maxSpeed(particles.velocities(d)) * dt +
                                                           settings.particles.contactMargin));
  if (groupBounds.empty() && proxyCount == 0) return;  // all rigid: nothing to gather
  for (std::uint32_t i = 0; i < bodies.size(); ++i) {
    Body& b = bodies[i];
    if (!b.alive || b.rep != Representation::Rigid || b.rigid.quarantined) continue;
    bool needed = b.proxy.ropePins > 0 || b.proxy.jointPins > 0;
    float above = 0.0f;  // mass of the particle groups overlapping it from above
    Vec3 aboveCentre = Vec3::Zero();
    if (!groupBounds.empty()) {
      btVector3 lo, hi;
      b.rigid.body->getAabb(lo, hi);
      const float travel = b.rigid.body->getLinearVelocity().length() * dt;
      const Aabb box = inflate({fromBt(lo), fromBt(hi)}, travel);
      const float centre = up.dot(fromBt(b.rigid.body->getCenterOfMassPosition()));
      for (std::size_t k = 0; k < groupBounds.size(); ++k) {
        if (!detail::overlap(box, groupBounds[k])) continue;
        needed = true;
        // The group's lowest point along `up` above the body's centre: it rests on the body
        // (or falls onto it), pushing it into whatever holds it.
        const Vec3 mid = 0.5f * (groupBounds[k].min + groupBounds[k].max);
        const Vec3 half = 0.5f * (groupBounds[k].max - groupBounds[k].min);
        if (up.dot(mid) - half.dot(up.cwiseAbs()) > centre) {
          above += groupMass[k];
          aboveCentre += groupMass[k] * groupCentre[k];
        }
      }
    }
    if (needed) {
      if (!ensureProxy(b).isSet()) continue;
      b.proxy.idle = 0;
      b.proxy.parked = false;
    } else if (b.proxy.handle.isSet() && !b.proxy.parked) {
      // Kept for a few steps (a body bouncing at a group's edge does not churn proxies), and
      // refreshed meanwhile so it never stands where the body no longer is; then parked.
      if (++b.proxy.idle > detail::kProxyIdleSteps) {
        parkProxy(b);
        continue;
      }
    } else {
      if (b.proxy.parked && ++b.proxy.idle > detail::kProxyParkedSteps) removeProxy(b);
      continue;
    }
    refreshProxy(b, dt);
    // Shock propagation (FleX, Macklin et al. 2014): a body Bullet holds up, with particles
    // resting on it from above, is heavier as the particles see it, so that they rest on it
    // instead of pushing it into its support within the particle step.
    float scale = 1.0f;
    if (above > 0.0f && supportedBody(i))
      scale = std::max(1.0f, settings.supportMassRatio * above * b.rigid.body->getInvMass());
    if (scale > 1.0f) b.proxy.loadCentre = aboveCentre / above;
    if (scale != b.proxy.massScale) {
      particles.setRigidProxyMassScale(b.proxy.handle, scale);
      b.proxy.massScale = scale;
    }
    b.proxy.used = true;
    proxied.push_back(i);
  }
  stackOnProxies();
}

// Rigid bodies resting, in Bullet's world, on a proxied body that Bullet does not hold up (it
// rests on particles): the particles carry them too. Their mass joins the proxy's for the
// particle step (a stack moves as one along up), and the write-back gives them the body's
// velocity change. Without it the particles stopped the bottom box alone each step while the
// boxes on it kept falling: the top box of a column resting on a cluster showed 0.33 m/s
// while standing still.
void HybridWorld::Impl::stackOnProxies() {
  stacked.clear();
  const float g = settings.gravity.norm();
  if (g <= 0.0f || proxied.empty()) return;
  const Vec3 up = -settings.gravity / g;
  ++stackStamp;
  bool any = false;
  for (std::uint32_t i : proxied) {
    Body& b = bodies[i];
    b.proxy.stackMass = 0.0f;
    if (b.proxy.massScale > 1.0f || b.rigid.body->isStaticOrKinematicObject() || supportedBody(i))
      continue;
    b.rigid.stackMark = stackStamp;
    stacked.emplace_back(i, i);
    any = true;
  }
  if (!any) return;
  climbStacks(*dispatcher, settings.contactSlop, up, [&](std::uint32_t t, std::uint32_t u) {
    Body& tb = bodies[t];
    if (bodies[u].rigid.stackMark != stackStamp || tb.rigid.stackMark == stackStamp) return false;
    if (!tb.alive || tb.rep != Representation::Rigid || tb.rigid.quarantined) return false;
    std::uint32_t root = u;
    for (const auto& [r, member] : stacked)
      if (member == u) root = r;
    tb.rigid.stackMark = stackStamp;
    stacked.emplace_back(root, t);
    bodies[root].proxy.stackMass += 1.0f / tb.rigid.body->getInvMass();
    return true;
  });
  for (std::uint32_t i : proxied) {
    Body& b = bodies[i];
    if (b.proxy.stackMass <= 0.0f) continue;
    const float scale = 1.0f + b.proxy.stackMass * b.rigid.body->getInvMass();
    particles.setRigidProxyMassScale(b.proxy.handle, scale);
    b.proxy.massScale = scale;
  }
}

// A body Bullet holds up: a contact (within the slop) whose normal points up (against gravity)
// into it from static geometry or from a body Bullet holds up, through stacks of any height.
// Computed for the whole world once per step, on the first question.
bool HybridWorld::Impl::supportedBody(std::uint32_t index) {
  if (supportStep != steps + 1) {
    supportStep = steps + 1;
    ++supportStamp;
    const float g = settings.gravity.norm();
    if (g > 0.0f) {
      const Vec3 up = -settings.gravity / g;
      const int n = dispatcher->getNumManifolds();
      auto held = [&](const btCollisionObject* o) {
        const int i = o->getUserIndex();
        return i < 0 ? o->isStaticOrKinematicObject()
                     : bodies[std::size_t(i)].rigid.supportMark == supportStamp;
      };
      // Passes until nothing changes: each pass climbs at least one level of a stack.
      for (bool changed = true; changed;) {
        changed = false;
        for (int m = 0; m < n; ++m) {
          const btPersistentManifold* mf = dispatcher->getManifoldByIndexInternal(m);
          const btCollisionObject* a = mf->getBody0();
          const btCollisionObject* b = mf->getBody1();
          if (!a->hasContactResponse() || !b->hasContactResponse()) continue;  // sensors
          for (int c = 0; c < mf->getNumContacts(); ++c) {
            const btManifoldPoint& cp = mf->getContactPoint(c);
            if (cp.getDistance() > settings.contactSlop) continue;
            const float along = up.dot(fromBt(cp.m_normalWorldOnB));  // from b toward a
            const btCollisionObject* top = along > 0.5f ? a : along < -0.5f ? b : nullptr;
            const btCollisionObject* under = top == a ? b : a;
            if (top == nullptr || top->getUserIndex() < 0 || !held(under)) continue;
            Body& t = bodies[std::size_t(top->getUserIndex())];
            if (t.rigid.supportMark == supportStamp) continue;
            t.rigid.supportMark = supportStamp;
            changed = true;
          }
        }
      }
    }
  }
  return bodies[index].rigid.supportMark == supportStamp;
}

// ---- 5. write back --------------------------------------------------------------------------

void HybridWorld::Impl::stageWriteBack() {
  lifted.clear();
  const float gNorm = settings.gravity.norm();
  const Vec3 up = gNorm > 0.0f ? Vec3(-settings.gravity / gNorm) : Vec3::Zero();
  for (std::uint32_t i : proxied) {
    Body& b = bodies[i];
    b.proxy.used = false;
    b.proxy.impulse = 0.0f;
    if (particleReport == nullptr) continue;
    const pbd::ProxyImpulse imp = particles.rigidProxyImpulse(b.proxy.handle);
    if (imp.linear.isZero(0.0f) && imp.angular.isZero(0.0f)) continue;
    if (b.kinematic()) continue;  // never pushed
    if (!imp.linear.allFinite() || !imp.angular.allFinite()) continue;
    // Exact angular momentum about the origin: whatever pose the body ends in, its total
    // L = c x P + I omega changes by exactly what the particles exerted about the origin.
    const Vec3 c0 = fromBt(b.rigid.body->getCenterOfMassPosition());
    const Vec3 p0 = fromBt(b.rigid.body->getLinearVelocity()) / b.rigid.body->getInvMass();
    const Vec3 omega0 = fromBt(b.rigid.body->getAngularVelocity());
    const Vec3 spin0 = worldInertia(b) * omega0;
    // A body Bullet does not hold up takes the proxy's end pose: the particles moved it during
    // the step, and the next step's proxy must start where this one ended. Otherwise the
    // contact reopens with an overlap that the particle world resolves with a velocity: a box
    // resting on a cluster sinks by g dt^2 in each Bullet step (the cluster is not in Bullet's
    // world) and was pushed back out at up to 2.5 m/s (a settled pile with one body switched
    // to particles); a free body hit by particles would lose momentum (moving the cluster by dx
    // changes its angular momentum about the origin by dx x p). A supported body keeps
    // Bullet's pose: its support holds it, and the impulse alone reaches Bullet's solver.
    if (!supportedBody(i)) {
      const Pose end = particles.rigidProxyPose(b.proxy.handle);
      if (end.position.allFinite() && end.orientation.coeffs().allFinite()) {
        if (up.squaredNorm() > 0.0f) lifted.emplace_back(i, up.dot(end.position - c0));
        b.rigid.body->setCenterOfMassTransform(
            btTransform(detail::bt(end.orientation), detail::bt(end.position)));
        b.rigid.body->updateInertiaTensor();
      }
    }
    const Vec3 c1 = fromBt(b.rigid.body->getCenterOfMassPosition());
    // Spin after = spin before + L_origin + c0 x P0 - c1 x (P0 + J). Without a pose change it is
    // L_origin - c x J, the impulses' moment about the centre where Bullet applies them; with
    // one it also absorbs the orbital term of the move, which cancels the lever-arm difference
    // to first order (the particles pushed the proxy at its moving centre).
    const Vec3 spin1 = spin0 + imp.angularAboutOrigin + c0.cross(p0) - c1.cross(p0 + imp.linear);
    if (b.proxy.stackMass > 0.0f) {
      // Bodies rest on it (stackOnProxies): the proxy stood for all of them, so each gets the
      // proxy's velocity change J / (M + stack), and the moment of the impulse is shared the
      // same way (the proxy's inertia was scaled with its mass).
      const float scale = b.proxy.massScale;
      const Vec3 dv = imp.linear / (scale / b.rigid.body->getInvMass());
      b.rigid.body->applyCentralImpulse(detail::bt(Vec3(imp.linear / scale)));
      b.rigid.body->applyTorqueImpulse(
          detail::bt(Vec3((spin1 - worldInertia(b) * omega0) / scale)));
      for (const auto& [root, member] : stacked) {
        if (root != i || member == i) continue;
        btRigidBody* on = bodies[member].rigid.body.get();
        on->setLinearVelocity(on->getLinearVelocity() + detail::bt(dv));
        on->activate(true);
      }
    } else if (b.proxy.massScale > 1.0f) {
      // Held up, with particles resting on it (shock propagation). The component along `up`
      // goes to Bullet whole: its support takes it. Sideways, the particles stood on a proxy
      // s times heavier than the body; handing the body the whole sideways impulse would make
      // it s / (cluster-to-body mass ratio) times more mobile than the proxy it stood for, and
      // a friction feedback between them diverges (measured: a 20 kg cluster on a 1 kg box
      // doubled its sideways jitter every two steps). The body gets the velocity change the
      // proxy had, J_t / s; the rest goes to its support, as static friction with the ground
      // would take it. The load of a resting cluster acts through its centre of mass (how it
      // spreads over the contacts of a nearly immovable proxy is undetermined, and whichever
      // edge took it would spin a light box).
      // The load along `up` is handed to Bullet at the start of the next rigid step, where the
      // support takes it within the solve: applied now, the resting body would end the step
      // moving into its support at the load's velocity (0.49 m/s for a 1 kg box under 3 kg of
      // bodies), which queries and the energy ledger would report until Bullet cancels it.
      const Vec3 normal = up.dot(imp.linear) * up;
      const Vec3 side = (imp.linear - normal) / b.proxy.massScale;
      const Vec3 arm = b.proxy.loadCentre - c1;
      b.rigid.body->applyCentralImpulse(detail::bt(side));
      b.rigid.body->applyTorqueImpulse(detail::bt(Vec3(arm.cross(side))));
      if (b.proxy.deferredImpulse.isZero(0.0f)) loaded.push_back(i);
      b.proxy.deferredImpulse += normal;
      b.proxy.deferredTorque += arm.cross(normal);
    } else {
      b.rigid.body->applyCentralImpulse(detail::bt(imp.linear));
      b.rigid.body->applyTorqueImpulse(detail::bt(Vec3(spin1 - worldInertia(b) * omega0)));
    }
    b.rigid.body->activate(true);
    b.proxy.impulse = imp.linear.norm();
  }
  carryStack();
}

// Bodies stacked on a body that took its proxy's end pose (they rest on it in Bullet's world,
// through stacks of any height) are moved by the same lift along up: Bullet moved the whole
// stack by its step, the particles set the bottom of it back, and the rest follows instead of
// opening an overlap that Bullet's split impulse closes only in part each step (measured: the
// top box of a column resting on a cluster sank 5 cm into the box below in 40 steps).
void HybridWorld::Impl::carryStack() {
  if (lifted.empty()) return;
  const float g = settings.gravity.norm();
  const Vec3 up = -settings.gravity / g;
  ++liftStamp;
  for (const auto& [i, l] : lifted) {
    bodies[i].rigid.liftMark = liftStamp;
    bodies[i].rigid.lift = l;
  }
  climbStacks(*dispatcher, settings.contactSlop, up, [&](std::uint32_t ti, std::uint32_t ui) {
    const Body& u = bodies[ui];
    Body& t = bodies[ti];
    if (u.rigid.liftMark != liftStamp || t.rigid.liftMark == liftStamp) return false;
    if (!t.alive || t.rep != Representation::Rigid || t.rigid.quarantined) return false;
    t.rigid.liftMark = liftStamp;
    t.rigid.lift = u.rigid.lift;
    btTransform tr = t.rigid.body->getCenterOfMassTransform();
    tr.setOrigin(tr.getOrigin() + detail::bt(Vec3(u.rigid.lift * up)));
    t.rigid.body->setCenterOfMassTransform(tr);
    // A body resting on one that rides on particles does not drift away from it: each Bullet
    // step left the two separating slowly (2-3 mm/s measured in a settled column), the end pose
    // set the lower one back and the lift carried the gap along, so it grew to 2.4 mm in a
    // second. When the cluster below became rigid again, the stack fell through the gap at up
    // to 0.13 m/s. A separation slower than a quarter of g dt is that drift, not a bounce.
    const Vec3 vt = fromBt(t.rigid.body->getLinearVelocity());
    const float apart = up.dot(vt - fromBt(u.rigid.body->getLinearVelocity()));
    if (apart > 0.0f && apart < 0.25f * g * settings.fixedDt)
      t.rigid.body->setLinearVelocity(detail::bt(Vec3(vt - apart * up)));
    return true;
  });
}

}  // namespace chimera
