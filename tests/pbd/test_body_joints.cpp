// Body joints (point, hinge, fixed) between groups as rigid bodies, proxies and the world.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "pbd_fixtures.h"

namespace chimera::pbd {
namespace {

constexpr float kDt = 1.0f / 60.0f;
constexpr float kPi = std::numbers::pi_v<float>;

// Moment of inertia of the group's particles about the axis `axis` through `point`.
double inertiaAbout(const ParticleWorld& w, GroupHandle g, const Vec3& point, const Vec3& axis) {
  double i = 0.0;
  const auto x = w.positions(g);
  const auto m = w.masses(g);
  for (std::size_t k = 0; k < x.size(); ++k) {
    const Vec3 r = x[k] - point;
    i += double(m[k]) * (r - r.dot(axis) * axis).squaredNorm();
  }
  return i;
}

BodyJointEnd worldAt(const Vec3& p) {
  BodyJointEnd e;
  e.frame.position = p;
  return e;
}

BodyJointEnd groupEnd(GroupHandle g, const Vec3& local) {
  BodyJointEnd e;
  e.group = g;
  e.frame.position = local;
  return e;
}

// A rigid cube hanging 0.5 m below a point joint to the world, released at 10 degrees: its
// period is the physical pendulum's 4 sqrt(I_p / (M g L)) K(sin(theta0 / 2)) (I_p about the
// pivot, from the particles). Tolerance 1 %: the sub-stepped XPBD joint's phase error at
// h = 1/600 s is of order (omega h)^2, far below it; the rest is the zero-crossing
// interpolation (linear within a step, ~0.1 %).
TEST(BodyJoints, PointJointPendulumPeriodMatchesThePhysicalPendulum) {
  const float len = 0.5f, theta0 = 10.0f * kPi / 180.0f;
  const Vec3 pivot(0, 2, 0);
  const Vec3 centre = pivot + len * Vec3(std::sin(theta0), -std::cos(theta0), 0);
  ParticleWorld world;
  const GroupHandle g = world.addGroup(test::cube(3, 0.05f, centre, 2.0f));
  BodyJointDef def;
  def.a = groupEnd(g, pivot - centre);  // the group's frame: world axes, its centre now
  def.b = worldAt(pivot);
  const BodyJointHandle j = world.addBodyJoint(def);
  std::vector<double> crossings;
  float prevX = world.centerOfMass(g).x();
  float worst = 0.0f;
  for (int s = 1; s <= 60 * 12 && crossings.size() < 5; ++s) {
    world.step(kDt);
    const float x = world.centerOfMass(g).x();
    if (prevX > 0 && x <= 0) crossings.push_back((s - 1 + prevX / (prevX - x)) * kDt);
    prevX = x;
    worst = std::max(worst, world.bodyJointResidual(j).position);
  }
  ASSERT_GE(crossings.size(), 5u);
  const double measured = (crossings.back() - crossings.front()) / (crossings.size() - 1);
  const double ip = inertiaAbout(world, g, pivot, Vec3::UnitZ());
  const double exact =
      4.0 * std::sqrt(ip / (2.0 * 9.81 * len)) * test::ellipticK(std::sin(theta0 / 2));
  EXPECT_NEAR(measured / exact, 1.0, 0.01) << "measured " << measured << " exact " << exact;
  // Hard joint, one iteration per sub-step: the anchor lags by about the centripetal and
  // gravitational acceleration times h^2 (~3e-5 m at h = 1/600 s); bound 1e-4 m.
  EXPECT_LT(worst, 1e-4f);
}

// A cube on a hinge to the world about z, spun about x and y as well: the hinge removes the
// off-axis spin and keeps the axes together. After 1 s the axis residual is below 1e-3 rad
// (one projection per sub-step leaves an error of order omega h times the coupling) and the
// anchor below 1e-4 m (as above); the spin about z is kept within 5 % (the projection only
// removes the components the hinge forbids).
TEST(BodyJoints, HingeKeepsItsAxisAndTheSpinAboutIt) {
  ParticleWorld world(WorldSettings{Vec3::Zero()});
  const Vec3 c(0, 1, 0);
  const GroupHandle g =
      world.addGroup(test::cube(3, 0.05f, c, 1.0f, 1.0f, Vec3::Zero(), Vec3(0.5f, -0.4f, 3.0f)));
  BodyJointDef def;
  def.kind = BodyJointKind::Hinge;
  def.a = groupEnd(g, Vec3(0.15f, 0, 0));
  def.b = worldAt(c + Vec3(0.15f, 0, 0));
  const BodyJointHandle j = world.addBodyJoint(def);
  for (int s = 0; s < 60; ++s) world.step(kDt);
  const BodyJointResidual r = world.bodyJointResidual(j);
  EXPECT_LT(r.angle, 1e-3f);
  EXPECT_LT(r.position, 1e-4f);
  const Vec3 l = world.angularMomentum(g, c + Vec3(0.15f, 0, 0));
  const double iz = inertiaAbout(world, g, c + Vec3(0.15f, 0, 0), Vec3::UnitZ());
  // The initial spin about z of the hinge axis (which does not pass through the centre).
  const double iz0 = inertiaAbout(world, g, world.centerOfMass(g), Vec3::UnitZ());
  EXPECT_NEAR(l.z() / iz, 3.0 * iz0 / iz, 0.05 * 3.0 * iz0 / iz);
}

// Limits: a cube on a horizontal hinge with limits of +-0.3 rad, pushed to swing beyond them.
// The hinge angle never exceeds a limit by more than 0.01 rad (the limit is projected once per
// sub-step: the overshoot is what one sub-step's motion, |omega| h ~ 3e-3 rad, leaves).
TEST(BodyJoints, HingeLimitsHold) {
  ParticleWorld world;
  const Vec3 c(0, 1, 0);
  const GroupHandle g =
      world.addGroup(test::cube(3, 0.05f, c, 1.0f, 1.0f, Vec3(2.0f, 0, 0), Vec3::Zero()));
  BodyJointDef def;
  def.kind = BodyJointKind::Hinge;
  def.a = worldAt(c + Vec3(0, 0.4f, 0));
  def.b = groupEnd(g, Vec3(0, 0.4f, 0));
  def.limited = true;
  def.lower = -0.3f;
  def.upper = 0.3f;
  const BodyJointHandle j = world.addBodyJoint(def);
  float lo = 0.0f, hi = 0.0f;
  for (int s = 0; s < 180; ++s) {
    world.step(kDt);
    const float a = world.bodyJointResidual(j).hingeAngle;
    lo = std::min(lo, a);
    hi = std::max(hi, a);
  }
  EXPECT_LT(hi, 0.3f + 0.01f);
  EXPECT_GT(lo, -0.3f - 0.01f);
  // It did reach both limits (a test that cannot fail otherwise).
  EXPECT_GT(hi, 0.29f);
  EXPECT_LT(lo, -0.29f);
}

// A fixed joint holds two cubes as one body while the pair swings from a point joint to the
// world. The two joints are projected one after the other once per sub-step, so the hang's
// correction (the swing's acceleration, ~30 m/s^2, times h^2 = 2.8e-6 s^2, times a lever ratio
// of ~4) is left in the fixed joint until the next sub-step: bounds 1e-3 m and 5e-3 rad
// (measured 3.7e-4 m, 2.1e-3 rad).
TEST(BodyJoints, FixedJointHoldsTwoCubesAsOne) {
  ParticleWorld world;
  const GroupHandle a = world.addGroup(test::cube(3, 0.05f, Vec3(0, 1, 0), 1.0f));
  const GroupHandle b = world.addGroup(test::cube(3, 0.05f, Vec3(0.31f, 1, 0), 3.0f));
  BodyJointDef fixed;
  fixed.kind = BodyJointKind::Fixed;
  fixed.a = groupEnd(a, Vec3(0.155f, 0, 0));
  fixed.b = groupEnd(b, Vec3(-0.155f, 0, 0));
  const BodyJointHandle j = world.addBodyJoint(fixed);
  BodyJointDef hang;
  hang.a = groupEnd(a, Vec3(-0.15f, 0.15f, 0));
  hang.b = worldAt(Vec3(-0.15f, 1.15f, 0));
  world.addBodyJoint(hang);
  float worstAngle = 0.0f, worstPos = 0.0f;
  for (int s = 0; s < 120; ++s) {
    world.step(kDt);
    const BodyJointResidual r = world.bodyJointResidual(j);
    worstAngle = std::max(worstAngle, r.angle);
    worstPos = std::max(worstPos, r.position);
  }
  EXPECT_LT(worstAngle, 5e-3f);
  EXPECT_LT(worstPos, 1e-3f);
  // It swung: the pair is far from where it started.
  EXPECT_GT((world.centerOfMass(b) - Vec3(0.31f, 1, 0)).norm(), 0.1f);
}

// Two cubes joined by a point joint in zero g: the joint's impulses are equal and opposite, so
// the pair's momentum is kept to float rounding (1e-5 relative over 600 sub-steps; before the
// translation was summed apart from the centre it drifted 5e-4).
TEST(BodyJoints, JointMomentumIsExchangedNotCreated) {
  ParticleWorld world(WorldSettings{Vec3::Zero()});
  const GroupHandle a =
      world.addGroup(test::cube(3, 0.05f, Vec3(0, 0, 0), 1.0f, 1.0f, Vec3(1.0f, 0.5f, 0)));
  const GroupHandle b = world.addGroup(test::cube(3, 0.05f, Vec3(0.4f, 0, 0), 2.0f));
  BodyJointDef def;
  def.a = groupEnd(a, Vec3(0.2f, 0, 0));
  def.b = groupEnd(b, Vec3(-0.2f, 0, 0));
  world.addBodyJoint(def);
  const Vec3 p0 = test::totalMomentum(world);
  for (int s = 0; s < 60; ++s) world.step(kDt);
  // Float sums of ~54 particles over 600 sub-steps: 1e-5 relative.
  EXPECT_LT((test::totalMomentum(world) - p0).norm(), 1e-5f * p0.norm());
  // b was pulled along.
  EXPECT_GT(world.linearMomentum(b).x(), 0.1f);
}

// A proxy hung from a group: the proxy feels the joint (its impulse is what the group lost).
TEST(BodyJoints, ProxyEndsReceiveTheJointImpulse) {
  ParticleWorld world(WorldSettings{Vec3::Zero()});
  const GroupHandle g =
      world.addGroup(test::cube(3, 0.05f, Vec3(0, 0, 0), 1.0f, 1.0f, Vec3(1.0f, 0, 0)));
  RigidProxyDef pd;
  pd.shapes.push_back(Collider::sphere(0.1f, Vec3::Zero()));
  pd.mass = 2.0f;
  pd.inertia = Vec3::Constant(0.008f);
  pd.pose.position = Vec3(-0.4f, 0, 0);
  const ProxyHandle p = world.addRigidProxy(pd);
  BodyJointDef def;
  def.a = groupEnd(g, Vec3(-0.2f, 0, 0));
  def.b.proxy = p;
  def.b.frame.position = Vec3(0.2f, 0, 0);
  const BodyJointHandle j = world.addBodyJoint(def);
  const Vec3 p0 = world.linearMomentum(g);
  world.step(kDt);
  const Vec3 lost = p0 - world.linearMomentum(g);
  const ProxyImpulse imp = world.rigidProxyImpulse(p);
  // Equal and opposite to float rounding of the sums (1e-5 N s on ~1 N s).
  EXPECT_LT((imp.linear - lost).norm(), 1e-5f);
  EXPECT_GT(imp.linear.x(), 0.1f);
  EXPECT_LT(world.bodyJointResidual(j).position, 1e-3f);
  // Removing the proxy removes the joint.
  world.removeRigidProxy(p);
  EXPECT_FALSE(world.contains(j));
}

TEST(BodyJoints, BadInputIsRefusedAndTheWorldIsUnchanged) {
  ParticleWorld world;
  const GroupHandle g = world.addGroup(test::cube(2, 0.05f, Vec3(0, 1, 0)));
  const GroupHandle h = world.addGroup(test::cube(2, 0.05f, Vec3(1, 1, 0)));
  auto refused = [&](const BodyJointDef& d, const char* what) {
    try {
      world.addBodyJoint(d);
      ADD_FAILURE() << "accepted: " << what;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  BodyJointDef d;
  d.a = groupEnd(g, Vec3::Zero());
  d.b = groupEnd(g, Vec3::Zero());
  refused(d, "same group");
  d.b = worldAt(Vec3::Zero());
  d.a = worldAt(Vec3::Zero());
  refused(d, "both ends are the world");
  d.a = groupEnd(g, Vec3(std::nanf(""), 0, 0));
  refused(d, "a.frame.position");
  d.a = groupEnd(g, Vec3::Zero());
  d.a.frame.orientation = Quat(0, 0, 0, 0);
  refused(d, "a.frame.orientation");
  d.a = groupEnd(g, Vec3::Zero());
  d.a.restShape = {Vec3::Zero()};
  refused(d, "restShape has 1 points");
  d.a = groupEnd(g, Vec3::Zero());
  d.limited = true;
  d.lower = 0.5f;
  d.upper = -0.5f;
  refused(d, "lower = 0.5");
  d.lower = -4.0f;
  refused(d, "lower = -4");
  d.limited = false;
  d.compliance = -1.0f;
  refused(d, "compliance");
  d.compliance = 0.0f;
  world.removeGroup(h);
  d.b = groupEnd(h, Vec3::Zero());
  refused(d, "stale");
  BodyJointHandle none;
  EXPECT_THROW(world.removeBodyJoint(none), Error);
  EXPECT_THROW(world.bodyJointResidual(none), Error);
  // Nothing was added: the first joint gets slot 0.
  d.b = worldAt(Vec3::Zero());
  const BodyJointHandle j = world.addBodyJoint(d);
  EXPECT_EQ(j.index, 0u);
  // Removing the group removes its joints.
  world.removeGroup(g);
  EXPECT_FALSE(world.contains(j));
}

}  // namespace
}  // namespace chimera::pbd
