// Body joints: point, hinge and fixed joints between groups (as rigid bodies), proxies and the
// world, solved as XPBD rigid-body constraints once per sub-step.
#include <Eigen/Cholesky>
#include <cmath>
#include <numbers>

#include "world_state.h"

namespace chimera::pbd {

namespace {

// A small rotation by the vector `theta` (rad, world frame) applied to q, first order
// (Mueller et al. 2020, eq. 8), normalised.
Quat rotated(const Quat& q, const Vec3& theta) {
  const Quat dq(0.0f, 0.5f * theta.x(), 0.5f * theta.y(), 0.5f * theta.z());
  Quat out = q;
  out.coeffs() += (dq * q).coeffs();
  return out.normalized();
}

// Bullet's hinge angle (btHingeConstraint::getHingeAngle): atan2(y_b . x_a, y_b . y_a).
float hingeAngleOf(const Quat& fa, const Quat& fb) {
  const Vec3 xa = fa * Vec3::UnitX(), ya = fa * Vec3::UnitY(), yb = fb * Vec3::UnitY();
  return std::atan2(yb.dot(xa), yb.dot(ya));
}

void validateEndFrame(const BodyJointEnd& e, const char* which) {
  if (!detail::finite(e.frame.position))
    fail("BodyJointDef.", which, ".frame.position = ", detail::str(e.frame.position),
         " must be finite");
  const float n = e.frame.orientation.norm();
  if (!std::isfinite(n) || std::fabs(n - 1.0f) > 1e-3f)
    fail("BodyJointDef.", which, ".frame.orientation has norm ", n,
         "; it must be a unit quaternion (within 1e-3)");
}

}  // namespace

// ---- the rigid state of an end --------------------------------------------------------------

JointBody ParticleWorld::Impl::jointBody(const JointEndC& e) const {
  JointBody s;
  if (e.kind == JointEndC::Kind::Proxy) {
    const ProxyRec& pr = proxies[e.slot];
    s.c = pr.pose.position;
    s.r = pr.pose.orientation;
    s.invMass = pr.invMass;
    const Mat3 rot = s.r.toRotationMatrix();
    s.invInertia = rot * pr.invInertiaLocal.asDiagonal() * rot.transpose();
  } else if (e.kind == JointEndC::Kind::Group) {
    const GroupRec& g = groups[slotDense[e.slot]];
    const std::uint32_t first = g.particles.first, n = g.particles.count;
    const Vec3 origin = x[first];  // offsets from a member keep the sums small
    Vec3 c = Vec3::Zero();
    float m = 0.0f;
    bool movable = !g.quarantined;
    for (std::uint32_t k = 0; k < n; ++k) {
      c += mass[first + k] * (x[first + k] - origin);
      m += mass[first + k];
      movable = movable && w[first + k] > 0.0f;
    }
    c /= m;
    Mat3 a = Mat3::Zero(), inertia = Mat3::Zero();
    for (std::uint32_t k = 0; k < n; ++k) {
      const Vec3 p = x[first + k] - origin - c;
      a += (mass[first + k] * p) * e.rest[k].transpose();
      inertia += mass[first + k] * (p.squaredNorm() * Mat3::Identity() - p * p.transpose());
    }
    s.c = s.c0 = origin + c;
    s.r = e.q;
    extractRotation(a, s.r, 20);
    if (movable) {
      s.invMass = 1.0f / m;
      s.invInertia = detail::safeInverseInertia(inertia);
    }
  }
  return s;
}

// The positional impulse `p` (N s times h) at a world point: the body moves by invMass p and
// turns by invInertia (r x p). A proxy takes it at once (its velocities by p / h, summed for
// its owner); a group's move is collected and applied by finishJointBody.
void ParticleWorld::Impl::moveJointBody(const JointEndC& e, JointBody& s, const Vec3& point,
                                        const Vec3& p, float h) {
  if (s.invMass <= 0.0f && s.invInertia.isZero(0.0f)) return;
  const Vec3 theta = s.invInertia * (point - s.c).cross(p);
  if (e.kind == JointEndC::Kind::Proxy) proxyCorrection(proxies[e.slot], point, p, h);
  s.c += s.invMass * p;
  s.shift += s.invMass * p;
  s.r = rotated(s.r, theta);
  s.turn = rotated(s.turn, theta);
}

// The angular impulse `p` (N m s times h): the body turns by invInertia p.
void ParticleWorld::Impl::turnJointBody(const JointEndC& e, JointBody& s, const Vec3& p, float h) {
  if (s.invInertia.isZero(0.0f)) return;
  const Vec3 theta = s.invInertia * p;
  if (e.kind == JointEndC::Kind::Proxy) {
    ProxyRec& pr = proxies[e.slot];
    pr.pose.orientation = rotated(pr.pose.orientation, theta);
    const Vec3 torque = p / h;
    pr.omega += s.invInertia * torque;
    pr.impulse.angular += torque;
    pr.impulse.angularAboutOrigin += torque;  // a couple has the same moment about any point
  }
  s.r = rotated(s.r, theta);
  s.turn = rotated(s.turn, theta);
}

// A group moves rigidly: x_i <- x_i + shift + (turn - Id) (x_i - c0), as corrections (so
// velocities, and a rigid cluster's momenta, see them as the joint's impulse). turn - Id is
// built as 2 w [v]x + 2 [v]x^2 (no 1 - cos cancellation), and the rounding left in the mass-
// weighted mean of the rotational part is removed, so the group's momentum changes by exactly
// M (c - c0) / h: without it two jointed cubes drifted 5e-4 relative in 1 s (zero g).
void ParticleWorld::Impl::finishJointBody(const JointEndC& e, const JointBody& s) {
  if (e.kind != JointEndC::Kind::Group) return;
  if (s.shift.isZero(0.0f) && s.turn.coeffs() == Quat::Identity().coeffs()) return;
  const GroupRec& g = groups[slotDense[e.slot]];
  const Vec3 u = s.turn.vec();
  Mat3 vx;
  vx << 0.0f, -u.z(), u.y(), u.z(), 0.0f, -u.x(), -u.y(), u.x(), 0.0f;
  const Mat3 turnMinusId = 2.0f * s.turn.w() * vx + 2.0f * vx * vx;
  Vec3 mean = Vec3::Zero();
  float m = 0.0f;
  for (std::uint32_t i = g.particles.first; i < g.particles.end(); ++i) {
    mean += mass[i] * (turnMinusId * (x[i] - s.c0));
    m += mass[i];
  }
  mean /= m;
  const Vec3& shift = s.shift;
  for (std::uint32_t i = g.particles.first; i < g.particles.end(); ++i)
    move(i, shift + (turnMinusId * (x[i] - s.c0) - mean));
}

// ---- the projection -------------------------------------------------------------------------

// One XPBD iteration per sub-step, with generalised inverse masses (Mueller, Macklin,
// Chentanez, Jeschke, Kim, "Detailed Rigid Body Simulation with Extended Position Based
// Dynamics", SCA 2020): w = 1/M + (r x n)^T I^-1 (r x n) for a point, n^T I^-1 n for a rotation.
// Angular parts first (axis alignment or relative rotation, then the hinge limits), the anchor
// last, so the anchor is what holds best.
void ParticleWorld::Impl::solveBodyJoints(float h) {
  if (liveJoints == 0) return;
  const float invH2 = 1.0f / (h * h);
  for (BodyJointC& j : joints) {
    if (!j.alive) continue;
    JointBody sa = jointBody(j.a), sb = jointBody(j.b);
    const float alpha = j.compliance * invH2;
    // Rotation correction: turn b by +mu n and a by -mu n until the error `err` (rad, a
    // rotation vector that takes b's frame toward a's) is gone.
    auto turnBoth = [&](const Vec3& err) {
      const float theta = err.norm();
      if (!(theta > 1e-9f)) return;
      const Vec3 n = err / theta;
      const float wsum = n.dot(sa.invInertia * n) + n.dot(sb.invInertia * n) + alpha;
      if (!(wsum > 0.0f)) return;
      const Vec3 p = (theta / wsum) * n;
      turnJointBody(j.b, sb, p, h);
      turnJointBody(j.a, sa, -p, h);
    };
    if (j.kind == BodyJointKind::Fixed) {
      // All three axes at once: p = (Ia^-1 + Ib^-1)^-1 err (a scalar projection along err
      // would turn an anisotropic body sideways, as for the anchor below).
      Quat e = (sa.r * j.a.frame.orientation) * (sb.r * j.b.frame.orientation).conjugate();
      if (e.w() < 0.0f) e.coeffs() = -e.coeffs();
      const Vec3 err = 2.0f * e.vec();
      const Eigen::LDLT<Mat3> ldlt(Mat3(sa.invInertia + sb.invInertia + alpha * Mat3::Identity()));
      if (err.squaredNorm() > 1e-18f && ldlt.info() == Eigen::Success && ldlt.isPositive()) {
        const Vec3 p = ldlt.solve(err);
        if (p.allFinite()) {
          turnJointBody(j.b, sb, p, h);
          turnJointBody(j.a, sa, -p, h);
        }
      }
    } else if (j.kind == BodyJointKind::Hinge) {
      const Vec3 za = sa.r * (j.a.frame.orientation * Vec3::UnitZ());
      const Vec3 zb = sb.r * (j.b.frame.orientation * Vec3::UnitZ());
      const Vec3 cross = zb.cross(za);
      const float sinA = cross.norm();
      if (sinA > 1e-9f) turnBoth(cross * (std::atan2(sinA, zb.dot(za)) / sinA));
      if (j.limited) {
        const float angle =
            hingeAngleOf(sa.r * j.a.frame.orientation, sb.r * j.b.frame.orientation);
        const float excess = angle - std::clamp(angle, j.lower, j.upper);
        // Turning b by +e about a's z axis lowers the hinge angle by e.
        if (excess != 0.0f) turnBoth(excess * (sa.r * (j.a.frame.orientation * Vec3::UnitZ())));
      }
    }
    // The anchor: C = pa - pb = 0 as one vector constraint. The point's displacement under an
    // impulse p is K p with K = (1/Ma + 1/Mb) Id - [ra]x Ia^-1 [ra]x - [rb]x Ib^-1 [rb]x, which
    // is not parallel to p: a scalar projection along (pa - pb) leaves a sideways error of
    // order (r^2 M / I) times the correction, which made a body hanging half a metre below its
    // anchor oscillate sideways and sag (Nyquist mode). p = K^-1 (pb - pa) removes it exactly
    // to first order.
    const Vec3 pa = sa.c + sa.r * j.a.frame.position, pb = sb.c + sb.r * j.b.frame.position;
    const Vec3 d = pa - pb;
    if (d.squaredNorm() > 1e-18f) {
      auto cross = [](const Vec3& r) {
        Mat3 m;
        m << 0.0f, -r.z(), r.y(), r.z(), 0.0f, -r.x(), -r.y(), r.x(), 0.0f;
        return m;
      };
      const Mat3 ca = cross(pa - sa.c), cb = cross(pb - sb.c);
      const Mat3 k = (sa.invMass + sb.invMass + alpha) * Mat3::Identity() -
                     ca * sa.invInertia * ca - cb * sb.invInertia * cb;
      const Eigen::LDLT<Mat3> ldlt(k);
      if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
        const Vec3 p = ldlt.solve(d);  // b takes +p, a takes -p
        if (p.allFinite()) {
          moveJointBody(j.a, sa, pa, -p, h);
          moveJointBody(j.b, sb, pb, p, h);
        }
      }
    }
    finishJointBody(j.a, sa);
    finishJointBody(j.b, sb);
    // The next sub-step's fit starts from this one's rotation.
    if (j.a.kind == JointEndC::Kind::Group) j.a.q = sa.r;
    if (j.b.kind == JointEndC::Kind::Group) j.b.q = sb.r;
  }
}

void ParticleWorld::Impl::removeJointsOf(JointEndC::Kind kind, std::uint32_t slot) {
  for (std::uint32_t k = 0; k < joints.size(); ++k) {
    BodyJointC& j = joints[k];
    if (!j.alive) continue;
    if ((j.a.kind == kind && j.a.slot == slot) || (j.b.kind == kind && j.b.slot == slot)) {
      j = BodyJointC{};
      jointSlots.release(k);
      --liveJoints;
    }
  }
}

// ---- the public interface -------------------------------------------------------------------

BodyJointHandle ParticleWorld::addBodyJoint(const BodyJointDef& def) {
  Impl& m = *impl_;
  if (def.kind != BodyJointKind::Point && def.kind != BodyJointKind::Hinge &&
      def.kind != BodyJointKind::Fixed)
    fail("BodyJointDef.kind = ", int(def.kind), " is not a BodyJointKind");
  JointEndC ends[2];
  const BodyJointEnd* in[2] = {&def.a, &def.b};
  const char* names[2] = {"a", "b"};
  for (int k = 0; k < 2; ++k) {
    const BodyJointEnd& e = *in[k];
    if (e.group.isSet() && e.proxy.isSet())
      fail("BodyJointDef.", names[k], " names both a group and a proxy; one end is one body");
    validateEndFrame(e, names[k]);
    ends[k].frame = {e.frame.position, e.frame.orientation.normalized()};
    if (e.group.isSet()) {
      const GroupRec& g = m.group(e.group);  // throws on a stale handle
      ends[k].kind = JointEndC::Kind::Group;
      ends[k].slot = e.group.index;
      if (!e.restShape.empty() && e.restShape.size() != g.particles.count)
        fail("BodyJointDef.", names[k], ".restShape has ", e.restShape.size(),
             " points; the group has ", g.particles.count, " particles");
      for (std::size_t i = 0; i < e.restShape.size(); ++i)
        if (!detail::finite(e.restShape[i]))
          fail("BodyJointDef.", names[k], ".restShape[", i, "] = ", detail::str(e.restShape[i]),
               " must be finite");
      const float qn = e.orientation.norm();
      if (!std::isfinite(qn) || std::fabs(qn - 1.0f) > 1e-3f)
        fail("BodyJointDef.", names[k], ".orientation has norm ", qn,
             "; it must be a unit quaternion (within 1e-3)");
      if (e.restShape.empty()) {
        Vec3 c = Vec3::Zero();
        float mass = 0.0f;
        for (std::uint32_t i = g.particles.first; i < g.particles.end(); ++i) {
          c += m.mass[i] * m.x[i];
          mass += m.mass[i];
        }
        c /= mass;
        for (std::uint32_t i = g.particles.first; i < g.particles.end(); ++i)
          ends[k].rest.push_back(m.x[i] - c);
        ends[k].q = Quat::Identity();
      } else {
        ends[k].rest = e.restShape;
        ends[k].q = e.orientation.normalized();
      }
    } else if (e.proxy.isSet()) {
      m.proxyRec(e.proxy);  // throws on a stale handle
      ends[k].kind = JointEndC::Kind::Proxy;
      ends[k].slot = e.proxy.index;
    }
  }
  if (ends[0].kind == JointEndC::Kind::World && ends[1].kind == JointEndC::Kind::World)
    fail("BodyJointDef: both ends are the world; at least one must be a group or a proxy");
  if (ends[0].kind == ends[1].kind && ends[0].slot == ends[1].slot)
    fail("BodyJointDef: both ends are the same ",
         ends[0].kind == JointEndC::Kind::Group ? "group" : "proxy", " (index ", ends[0].slot, ")");
  if (def.limited) {
    const float pi = std::numbers::pi_v<float>;
    if (!std::isfinite(def.lower) || def.lower < -pi || def.lower > pi)
      fail("BodyJointDef.lower = ", def.lower, " must be finite and in [-pi, pi]");
    if (!std::isfinite(def.upper) || def.upper < -pi || def.upper > pi)
      fail("BodyJointDef.upper = ", def.upper, " must be finite and in [-pi, pi]");
    if (def.lower > def.upper)
      fail("BodyJointDef.lower = ", def.lower, " is above BodyJointDef.upper = ", def.upper);
  }
  detail::requireNonNegative("BodyJointDef.compliance", def.compliance);

  const BodyJointHandle id = m.jointSlots.acquire();
  if (id.index == m.joints.size()) m.joints.emplace_back();
  BodyJointC& j = m.joints[id.index];
  j.a = std::move(ends[0]);
  j.b = std::move(ends[1]);
  j.kind = def.kind;
  j.limited = def.limited;
  j.lower = def.lower;
  j.upper = def.upper;
  j.compliance = def.compliance;
  j.alive = true;
  ++m.liveJoints;
  return id;
}

void ParticleWorld::removeBodyJoint(BodyJointHandle h) {
  Impl& m = *impl_;
  const std::uint32_t k = m.jointSlots.require(h, "body joint handle");
  m.joints[k] = detail::BodyJointC{};
  m.jointSlots.release(k);
  --m.liveJoints;
}

bool ParticleWorld::contains(BodyJointHandle h) const {
  return impl_->jointSlots.contains(h);
}

BodyJointResidual ParticleWorld::bodyJointResidual(BodyJointHandle h) const {
  const Impl& m = *impl_;
  const BodyJointC& j = m.joints[m.jointSlots.require(h, "body joint handle")];
  const JointBody sa = m.jointBody(j.a), sb = m.jointBody(j.b);
  BodyJointResidual r;
  r.position = ((sa.c + sa.r * j.a.frame.position) - (sb.c + sb.r * j.b.frame.position)).norm();
  const Quat fa = sa.r * j.a.frame.orientation, fb = sb.r * j.b.frame.orientation;
  if (j.kind == BodyJointKind::Fixed) {
    r.angle = fa.angularDistance(fb);
  } else if (j.kind == BodyJointKind::Hinge) {
    const Vec3 za = fa * Vec3::UnitZ(), zb = fb * Vec3::UnitZ();
    r.angle = std::atan2(za.cross(zb).norm(), za.dot(zb));
    r.hingeAngle = hingeAngleOf(fa, fb);
  }
  return r;
}

}  // namespace chimera::pbd
