// Joints between bodies: Bullet constraints while both ends are rigid, particle-world joints
// while either end is particles, converted at the step boundary of a switch.
#include "world_impl.h"

#include <cmath>
#include <numbers>

namespace chimera {

using detail::Body;
using detail::fail;
using detail::finite;
using detail::fromBt;
using detail::Joint;
using detail::kNone;

namespace {

pbd::BodyJointKind particleKind(JointKind k) {
  switch (k) {
    case JointKind::Fixed:
      return pbd::BodyJointKind::Fixed;
    case JointKind::Hinge:
      return pbd::BodyJointKind::Hinge;
    case JointKind::Ball:
      break;
  }
  return pbd::BodyJointKind::Point;
}

// Bullet's hinge angle (btHingeConstraint::getHingeAngle) of two joint frames, world frame.
float hingeAngleOf(const Quat& fa, const Quat& fb) {
  const Vec3 xa = fa * Vec3::UnitX(), ya = fa * Vec3::UnitY(), yb = fb * Vec3::UnitY();
  return std::atan2(yb.dot(xa), yb.dot(ya));
}

}  // namespace

// ---- realisation ----------------------------------------------------------------------------

void HybridWorld::Impl::realizeJoint(Joint& j, bool inParticles) {
  Body& a = bodies[j.a];
  Body* b = j.b == kNone ? nullptr : &bodies[j.b];
  j.repA = a.rep;
  j.repB = b ? b->rep : Representation::Rigid;
  j.inParticles = inParticles;
  j.realized = true;
  if (!inParticles) {
    // Bullet: the frames are the body frames Bullet uses (centre of mass, orientation).
    btRigidBody& ra = *a.rigid.body;
    btRigidBody& rb = b ? *b->rigid.body : btTypedConstraint::getFixedBody();
    const btTransform fa(detail::bt(j.frameA), detail::bt(j.def.anchorA));
    const btTransform fb(detail::bt(j.frameB), detail::bt(j.def.anchorB));
    switch (j.def.kind) {
      case JointKind::Ball:
        j.bullet = std::make_unique<btPoint2PointConstraint>(ra, rb, detail::bt(j.def.anchorA),
                                                             detail::bt(j.def.anchorB));
        break;
      case JointKind::Hinge: {
        auto h = std::make_unique<btHingeConstraint>(ra, rb, fa, fb, false);
        if (j.def.limited) h->setLimit(j.def.lower, j.def.upper);
        j.bullet = std::move(h);
        break;
      }
      case JointKind::Fixed:
        j.bullet = std::make_unique<btFixedConstraint>(ra, rb, fa, fb);
        break;
    }
    world->addConstraint(j.bullet.get(), false);
    ra.activate(true);
    if (b) rb.activate(true);
    return;
  }
  // The particle world: a cluster end is its group moved as a rigid body in the frame of the
  // template's rest offsets (its body frame), a rigid end its proxy (kept while pinned).
  pbd::BodyJointDef d;
  d.kind = particleKind(j.def.kind);
  d.limited = j.def.kind == JointKind::Hinge && j.def.limited;
  d.lower = j.def.lower;
  d.upper = j.def.upper;
  auto end = [&](Body& body, pbd::BodyJointEnd& e, bool& pin) {
    if (body.rep == Representation::Particles) {
      e.group = body.particle.group;
      e.restShape = body.cluster->restOffsets;
      e.orientation = body.particle.pose.orientation;
      return true;
    }
    if (!ensureProxy(body).isSet()) return false;
    e.proxy = body.proxy.handle;
    ++body.proxy.jointPins;
    pin = true;
    return true;
  };
  d.a.frame = {j.def.anchorA, j.frameA};
  d.b.frame = {j.def.anchorB, j.frameB};
  bool ok = end(a, d.a, j.pinA);
  if (ok && b) ok = end(*b, d.b, j.pinB);
  if (ok) {
    try {
      j.particle = particles.addBodyJoint(d);
    } catch (const Error&) {
      j.particle = {};
    }
  }
}

void HybridWorld::Impl::unrealizeJoint(Joint& j) {
  if (j.bullet) {
    world->removeConstraint(j.bullet.get());
    j.bullet.reset();
  }
  // Removed with its group or proxy when an end switched: then the handle is already stale.
  if (j.particle.isSet() && particles.contains(j.particle)) particles.removeBodyJoint(j.particle);
  j.particle = {};
  if (j.pinA) --bodies[j.a].proxy.jointPins;
  if (j.pinB) --bodies[j.b].proxy.jointPins;
  j.pinA = j.pinB = false;
}

void HybridWorld::Impl::refreshJoints() {
  if (liveJoints == 0) return;
  // Jointed groups of bodies (union-find over body indices, smaller index as root).
  jointRoot.resize(bodies.size());
  for (std::uint32_t i = 0; i < bodies.size(); ++i) jointRoot[i] = i;
  auto find = [&](std::uint32_t i) {
    while (jointRoot[i] != i) i = jointRoot[i] = jointRoot[jointRoot[i]];
    return i;
  };
  for (const Joint& j : joints) {
    if (!j.alive || j.b == kNone) continue;
    const std::uint32_t ra = find(j.a), rb = find(j.b);
    if (ra != rb) jointRoot[std::max(ra, rb)] = std::min(ra, rb);
  }
  // A group with a body in Particles is solved by the particle world as a whole: a rigid body
  // in it, held by a Bullet constraint in Bullet's step and pulled through its proxy in the
  // particle step, was pulled off its Bullet joint each step (1 cm in a two-body pendulum).
  jointParticles.assign(bodies.size(), 0);
  for (const Joint& j : joints) {
    if (!j.alive) continue;
    if (bodies[j.a].rep == Representation::Particles) jointParticles[find(j.a)] = 1;
    if (j.b != kNone && bodies[j.b].rep == Representation::Particles) jointParticles[find(j.b)] = 1;
  }
  for (Joint& j : joints) {
    if (!j.alive) continue;
    const bool want = jointParticles[find(j.a)] != 0;
    const Representation ra = bodies[j.a].rep;
    const Representation rb = j.b == kNone ? Representation::Rigid : bodies[j.b].rep;
    if (j.realized && want == j.inParticles && (!want || (ra == j.repA && rb == j.repB))) continue;
    unrealizeJoint(j);
    realizeJoint(j, want);
  }
}

void HybridWorld::Impl::removeJointsOf(std::uint32_t body) {
  if (bodies[body].joints == 0) return;
  for (std::uint32_t k = 0; k < joints.size(); ++k) {
    Joint& j = joints[k];
    if (!j.alive || (j.a != body && j.b != body)) continue;
    unrealizeJoint(j);
    --bodies[j.a].joints;
    if (j.b != kNone) --bodies[j.b].joints;
    j = Joint{};
    jointSlots.release(k);
    --liveJoints;
  }
  refreshJoints();  // the jointed groups it was in may go back to Bullet
}

// ---- the public interface -------------------------------------------------------------------

JointId HybridWorld::addJoint(const JointDef& def) {
  Impl& w = *impl_;
  if (def.kind != JointKind::Fixed && def.kind != JointKind::Ball && def.kind != JointKind::Hinge)
    fail("JointDef.kind = ", int(def.kind), " is not a JointKind");
  if (!def.bodyA.isSet()) fail("JointDef.bodyA is unset; body A is required (B may be the world)");
  const std::uint32_t a = w.indexOf(def.bodyA);
  const std::uint32_t b = def.bodyB.isSet() ? w.indexOf(def.bodyB) : kNone;
  if (a == b) fail("JointDef.bodyA and JointDef.bodyB are the same body (index ", a, ")");
  if (!finite(def.anchorA))
    fail("JointDef.anchorA = (", def.anchorA.x(), ", ", def.anchorA.y(), ", ", def.anchorA.z(),
         ") must be finite");
  if (!finite(def.anchorB))
    fail("JointDef.anchorB = (", def.anchorB.x(), ", ", def.anchorB.y(), ", ", def.anchorB.z(),
         ") must be finite");
  validatePositionLimits(def.anchorA, "JointDef.anchorA");  // the world extent (limits.h)
  validatePositionLimits(def.anchorB, "JointDef.anchorB");
  const float axisLength = def.axis.norm();
  if (def.kind == JointKind::Hinge && !(std::isfinite(axisLength) && axisLength > 1e-6f))
    fail("JointDef.axis = (", def.axis.x(), ", ", def.axis.y(), ", ", def.axis.z(),
         ") must be finite and non-zero (length > 1e-6)");
  if (def.kind == JointKind::Hinge && def.limited) {
    const float pi = std::numbers::pi_v<float>;
    if (!std::isfinite(def.lower) || def.lower < -pi || def.lower > pi)
      fail("JointDef.lower = ", def.lower, " must be finite and in [-pi, pi]");
    if (!std::isfinite(def.upper) || def.upper < -pi || def.upper > pi)
      fail("JointDef.upper = ", def.upper, " must be finite and in [-pi, pi]");
    if (def.lower > def.upper)
      fail("JointDef.lower = ", def.lower, " is above JointDef.upper = ", def.upper);
  }
  if (w.bodies[a].kinematic() && (b == kNone || w.bodies[b].kinematic()))
    fail("JointDef: body A (index ", a, ") is kinematic and ",
         b == kNone ? "B is the world" : "so is body B",
         "; a joint needs a dynamic body at one end");

  // The joint frame: Hinge, z along the axis; otherwise A's body frame. B's frame is the same
  // world orientation now, in B's body frame (the world's for the world), so the hinge angle
  // and a fixed joint's relative rotation are 0 now.
  const Quat qa = transform(def.bodyA).orientation;
  const Quat qb = b == kNone ? Quat::Identity() : transform(def.bodyB).orientation;
  Joint j;
  j.def = def;
  j.a = a;
  j.b = b;
  if (def.kind == JointKind::Hinge) {
    j.def.axis = def.axis / axisLength;
    j.frameA = Quat::FromTwoVectors(Vec3::UnitZ(), j.def.axis).normalized();
  }
  j.frameB = (qb.conjugate() * qa * j.frameA).normalized();
  j.alive = true;

  const JointId id = w.jointSlots.acquire();
  if (id.index == w.joints.size()) w.joints.emplace_back();
  w.joints[id.index] = std::move(j);
  ++w.liveJoints;
  ++w.bodies[a].joints;
  if (b != kNone) ++w.bodies[b].joints;
  w.refreshJoints();  // realises it, and its jointed group if it joined two
  return id;
}

void HybridWorld::removeJoint(JointId id) {
  Impl& w = *impl_;
  const std::uint32_t k = w.jointSlots.require(id, "JointId");
  Joint& j = w.joints[k];
  w.unrealizeJoint(j);
  --w.bodies[j.a].joints;
  if (j.b != kNone) --w.bodies[j.b].joints;
  j = Joint{};
  w.jointSlots.release(k);
  --w.liveJoints;
  w.refreshJoints();
}

bool HybridWorld::contains(JointId id) const {
  return impl_->jointSlots.contains(id);
}

std::vector<JointId> HybridWorld::joints() const {
  std::vector<JointId> out;
  for (std::uint32_t k = 0; k < impl_->joints.size(); ++k)
    if (impl_->joints[k].alive) out.push_back(impl_->jointSlots.idOf(k));
  return out;
}

JointState HybridWorld::jointState(JointId id) const {
  const Impl& w = *impl_;
  const Joint& j = w.joints[w.jointSlots.require(id, "JointId")];
  const Pose pa = transform(w.idOf(j.a));
  const Pose pb = j.b == kNone ? Pose{} : transform(w.idOf(j.b));
  JointState s;
  s.anchorA = pa.position + pa.orientation * j.def.anchorA;
  s.anchorB = pb.position + pb.orientation * j.def.anchorB;
  const Quat fa = pa.orientation * j.frameA, fb = pb.orientation * j.frameB;
  s.axisA = fa * Vec3::UnitZ();
  s.axisB = fb * Vec3::UnitZ();
  s.hingeAngle = hingeAngleOf(fa, fb);
  s.angleError = fa.angularDistance(fb);
  s.bullet = j.bullet != nullptr;
  return s;
}

}  // namespace chimera
