// Joints between bodies in both representations and across switches (hybrid/README.md,
// "Joints").
#include <chimera/hybrid/hybrid.h>

#include <btBulletDynamicsCommon.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "../pbd/pbd_fixtures.h"  // ellipticK
#include "hybrid_fixtures.h"

namespace chimera {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;
constexpr float kG = 9.81f;
constexpr float kDt = 1.0f / 60.0f;

using test::boxDef;

// A rotation by `angle` about z through `pivot`, applied to a body definition.
BodyDef swung(BodyDef d, const Vec3& pivot, float angle) {
  const Quat q(Eigen::AngleAxisf(angle, Vec3::UnitZ()));
  d.pose.position = pivot + q * (d.pose.position - pivot);
  d.pose.orientation = q * d.pose.orientation;
  return d;
}

// Bullet puts a body to sleep after 2 s below 0.8 m/s and 1 rad/s, and a small pendulum swings
// slower than that: the pendulums here never sleep (the thresholds survive switches).
void neverSleeps(HybridWorld& w, BodyId id) {
  w.bulletBody(id)->setSleepingThresholds(0.0f, 0.0f);
}

// Mean period from the times x crosses 0 downwards (x > 0 to x <= 0), linearly interpolated.
struct Crossings {
  std::vector<double> t;
  float prev = 0.0f;
  bool started = false;
  void add(int step, float x) {
    if (started && prev > 0.0f && x <= 0.0f) t.push_back((step - 1 + prev / (prev - x)) * kDt);
    prev = x;
    started = true;
  }
  double period() const { return (t.back() - t.front()) / double(t.size() - 1); }
};

// Switches: every `every` steps the next of a fixed cycle (A to particles, A back, B to
// particles, B back, both to particles, both back).
void cycleSwitches(HybridWorld& w, int step, int every, BodyId a, BodyId b) {
  if (step == 0 || step % every != 0) return;
  const int phase = (step / every) % 6;
  const Representation P = Representation::Particles, R = Representation::Rigid;
  switch (phase) {
    case 1:
      w.requestSwitch(a, P);
      break;
    case 2:
      w.requestSwitch(a, R);
      break;
    case 3:
      if (b.isSet()) w.requestSwitch(b, P);
      break;
    case 4:
      if (b.isSet()) w.requestSwitch(b, R);
      break;
    case 5:
      w.requestSwitch(a, P);
      if (b.isSet()) w.requestSwitch(b, P);
      break;
    default:
      w.requestSwitch(a, R);
      if (b.isSet()) w.requestSwitch(b, R);
      break;
  }
}

// ---- one body on a ball joint ---------------------------------------------------------------

// A 0.1 x 0.4 x 0.1 m box of 1 kg hanging from the world by a ball joint 2 cm above its top,
// released at 8 degrees. Physical pendulum: T = 4 sqrt(I_p / (m g L)) K(sin(theta0 / 2)),
// L = 0.22 m, I_p = I_zz + m L^2 with Bullet's box inertia m (x^2 + y^2) / 3 (half extents).
struct SinglePendulum {
  static constexpr float kTheta0 = 8.0f * kPi / 180.0f;
  Vec3 pivot{0.0f, 3.0f, 0.0f};
  HybridWorld w;
  BodyId a;
  JointId j;
  explicit SinglePendulum(Representation rep, float theta0 = kTheta0) {
    BodyDef d = boxDef(Vec3(0.05f, 0.2f, 0.05f), 1.0f, pivot - Vec3(0, 0.22f, 0), rep);
    d.material.friction = 0.0f;
    a = w.createBody(swung(d, pivot, theta0));
    neverSleeps(w, a);
    JointDef jd;
    jd.bodyA = a;
    jd.anchorA = Vec3(0, 0.22f, 0);
    jd.anchorB = pivot;
    j = w.addJoint(jd);
  }
  static double analyticPeriod() {
    const double m = 1.0, L = 0.22, izz = m * (0.05 * 0.05 + 0.2 * 0.2) / 3.0;
    return 4.0 * std::sqrt((izz + m * L * L) / (m * kG * L)) *
           pbd::test::ellipticK(std::sin(kTheta0 / 2));
  }
};

// Within 1 % of the analytic period rigid (Bullet's point-to-point joint), as particles (the
// particle world's joint on the cluster's fitted frame) and switching every 10 steps; the
// crossing interpolation is linear within a step (~0.1 %), and the semi-implicit integrators
// err by O((omega dt)^2) ~ 0.2 % at omega = 6.3 rad/s, dt = 1/60 s.
TEST(Joints, BallJointPendulumKeepsTheAnalyticPeriodInEveryRepresentation) {
  const double exact = SinglePendulum::analyticPeriod();
  for (int mode = 0; mode < 3; ++mode) {
    SinglePendulum p(mode == 1 ? Representation::Particles : Representation::Rigid);
    Crossings c;
    float drift = 0.0f;
    for (int s = 0; s < 60 * 8 && c.t.size() < 8; ++s) {
      if (mode == 2) cycleSwitches(p.w, s, 10, p.a, {});
      p.w.step();
      c.add(s + 1, p.w.centerOfMass(p.a).x());
      const JointState js = p.w.jointState(p.j);
      drift = std::max(drift, (js.anchorA - js.anchorB).norm());
    }
    ASSERT_GE(c.t.size(), 5u) << "mode " << mode;
    std::printf("[ measured ] mode %d period %.5f s (analytic %.5f), anchor drift %.2e m\n", mode,
                c.period(), exact, drift);
    EXPECT_NEAR(c.period() / exact, 1.0, 0.01) << "mode " << mode;
    // The anchor holds to 1 mm in every mode (Bullet's joint is solved to its error reduction
    // parameter each step; the particle joint is projected each sub-step).
    EXPECT_LT(drift, 1e-3f) << "mode " << mode;
  }
}

// ---- two bodies -----------------------------------------------------------------------------

// Body A hangs from the world by a ball joint 2 cm above its top, body B from A by a ball
// joint 2 cm below A's bottom (each 0.1 x 0.4 x 0.1 m, 1 kg), released as a straight chain at
// 6 degrees. The reference is the same chain all rigid (Bullet).
struct DoublePendulum {
  Vec3 pivot{0.0f, 3.0f, 0.0f};
  HybridWorld w;
  BodyId a, b;
  JointId top, middle;
  explicit DoublePendulum(Representation rep) {
    const float theta0 = 6.0f * kPi / 180.0f;
    BodyDef da = boxDef(Vec3(0.05f, 0.2f, 0.05f), 1.0f, pivot - Vec3(0, 0.22f, 0), rep);
    BodyDef db = boxDef(Vec3(0.05f, 0.2f, 0.05f), 1.0f, pivot - Vec3(0, 0.66f, 0), rep);
    da.material.friction = db.material.friction = 0.0f;
    a = w.createBody(swung(da, pivot, theta0));
    b = w.createBody(swung(db, pivot, theta0));
    neverSleeps(w, a);
    neverSleeps(w, b);
    JointDef j1;
    j1.bodyA = a;
    j1.anchorA = Vec3(0, 0.22f, 0);
    j1.anchorB = pivot;
    top = w.addJoint(j1);
    JointDef j2;
    j2.bodyA = a;
    j2.bodyB = b;
    j2.anchorA = Vec3(0, -0.22f, 0);
    j2.anchorB = Vec3(0, 0.22f, 0);
    middle = w.addJoint(j2);
  }
};

// The lower body's mean period (8 downward crossings) with switches of either body and of both
// every 15 steps is within 1 % of the all-rigid chain's; so is the all-particles chain's.
TEST(Joints, TwoBodyPendulumKeepsItsPeriodAcrossSwitchesOfEitherBody) {
  double periods[3] = {0, 0, 0};
  int switches = 0;
  for (int mode = 0; mode < 3; ++mode) {
    DoublePendulum p(mode == 1 ? Representation::Particles : Representation::Rigid);
    Crossings c;
    float drift = 0.0f;
    for (int s = 0; s < 60 * 10 && c.t.size() < 8; ++s) {
      if (mode == 2) cycleSwitches(p.w, s, 15, p.a, p.b);
      switches += int(p.w.step().switches.size());
      c.add(s + 1, p.w.centerOfMass(p.b).x());
      for (JointId j : {p.top, p.middle}) {
        const JointState js = p.w.jointState(j);
        drift = std::max(drift, (js.anchorA - js.anchorB).norm());
      }
    }
    ASSERT_GE(c.t.size(), 5u) << "mode " << mode;
    periods[mode] = c.period();
    std::printf("[ measured ] mode %d period %.5f s, anchor drift %.2e m\n", mode, c.period(),
                drift);
    EXPECT_LT(drift, 2e-3f) << "mode " << mode;  // both joints, as above, plus the chain's sag
  }
  EXPECT_GE(switches, 20);  // the switched run did switch, both bodies, many times
  EXPECT_NEAR(periods[1] / periods[0], 1.0, 0.01);
  EXPECT_NEAR(periods[2] / periods[0], 1.0, 0.01);
}

// ---- energy ---------------------------------------------------------------------------------

// Frictionless ball-joint pendulum (released at 20 degrees) switched every 7 steps (particles,
// rigid, ...), 300 steps, 43 switches. Energy E = I_p thetadot^2 / 2 + m g y of the swing angle
// about z, thetadot in one convention: the particle world's is the velocity at the step time;
// Bullet's stored one lags it by the gravity's angular acceleration times dt / 2
// (hybrid/README.md, "Bullet's staggered-velocity convention"), which is added back.
// Bullet's joint stretches under the swing (its position error is corrected by a fraction per
// step: the measured anchor drift d), lowering the centre by up to d; a switch to particles
// closes it, which raises E by up to m g d (and Bullet's orientation lags the same way, hence
// the factor 1.25). Bound on the largest rise over any window of up to 5 steps:
// 1.25 m g d_max + 0.5 % of the swing energy (measured: 5.1 mJ against m g d_max = 4.5 mJ, of
// 130 mJ; a switch that changed the velocity at the anchor by 5 cm/s would add 4 %).
TEST(Joints, PendulumEnergyDoesNotRiseAcrossSwitches) {
  SinglePendulum p(Representation::Rigid, 20.0f * kPi / 180.0f);
  const double m = 1.0, L = 0.22, izz = m * (0.05 * 0.05 + 0.2 * 0.2) / 3.0, ip = izz + m * L * L;
  auto energy = [&] {
    const Vec3 r = p.w.centerOfMass(p.a) - p.pivot;
    double thetaDot = p.w.angularVelocity(p.a).z();
    if (p.w.representation(p.a) == Representation::Rigid) {
      const double sinTheta = r.x() / r.norm();
      thetaDot += 0.5 * kDt * (-m * kG * L * sinTheta / ip);
    }
    return 0.5 * ip * thetaDot * thetaDot + m * kG * r.y();
  };
  const double bottom = -m * kG * L;
  std::vector<double> e{energy()};
  const double swing = e[0] - bottom;
  int switches = 0;
  float drift = 0.0f;
  for (int s = 0; s < 300; ++s) {
    if (s > 0 && s % 7 == 0)
      p.w.requestSwitch(p.a, (s / 7) % 2 ? Representation::Particles : Representation::Rigid);
    switches += int(p.w.step().switches.size());
    e.push_back(energy());
    const JointState js = p.w.jointState(p.j);
    drift = std::max(drift, (js.anchorA - js.anchorB).norm());
  }
  double rise5 = 0.0;
  for (std::size_t i = 0; i < e.size(); ++i)
    for (std::size_t k = i + 1; k < e.size() && k <= i + 5; ++k)
      rise5 = std::max(rise5, e[k] - e[i]);
  const double bound = 1.25 * m * kG * drift + 0.005 * swing;
  std::printf(
      "[ measured ] swing %.5f J, largest 5-step rise %.2e J (%.2f %%), bound %.2e J "
      "(drift %.2e m), after 5 s %.5f J\n",
      swing, rise5, 100.0 * rise5 / swing, bound, drift, e.back() - bottom);
  EXPECT_GE(switches, 40);
  EXPECT_LT(rise5, bound);
}

// ---- hinges ----------------------------------------------------------------------------------

// A 0.8 x 2 x 0.05 m door of 10 kg on a vertical hinge 2 cm beyond its edge, spun about it.
struct Door {
  HybridWorld w;
  BodyId door;
  JointId hinge;
  explicit Door(bool limited, float spin) {
    BodyDef d = boxDef(Vec3(0.4f, 1.0f, 0.025f), 10.0f, Vec3(0.42f, 1.0f, 0.0f));
    d.angularVelocity = Vec3(0, spin, 0);
    d.linearVelocity = Vec3(0, spin, 0).cross(Vec3(0.42f, 0, 0));
    door = w.createBody(d);
    neverSleeps(w, door);
    JointDef j;
    j.kind = JointKind::Hinge;
    j.bodyA = door;
    j.anchorA = Vec3(-0.42f, 0, 0);
    j.anchorB = Vec3(0, 1.0f, 0);
    j.axis = Vec3::UnitY();
    j.limited = limited;
    j.lower = -0.5f;
    j.upper = 0.5f;
    hinge = w.addJoint(j);
  }
};

// The door swings 2 s at 1 rad/s switching every 20 steps. It stays on its hinge: the anchors
// within 5 mm of each other (Bullet's hinge carries the 98 N weight with a position error it
// reduces by a fraction per step: measured 3.0 mm) and the axes within 0.01 rad; the spin about the
// hinge changes across a switch by less than 1 % (the velocity at the anchor is continuous and
// the hinge is frictionless: only Bullet's and the particle world's own integration differ).
TEST(Joints, HingeDoorStaysOnItsHingeWhileItSwitches) {
  Door d(false, 1.0f);
  float drift = 0.0f, axis = 0.0f, jump = 0.0f;
  int switches = 0;
  for (int s = 0; s < 120; ++s) {
    if (s > 0 && s % 20 == 0)
      d.w.requestSwitch(d.door, (s / 20) % 2 ? Representation::Particles : Representation::Rigid);
    const float before = d.w.angularVelocity(d.door).y();
    const auto n = d.w.step().switches.size();
    switches += int(n);
    if (n > 0) jump = std::max(jump, std::fabs(d.w.angularVelocity(d.door).y() - before));
    const JointState js = d.w.jointState(d.hinge);
    drift = std::max(drift, (js.anchorA - js.anchorB).norm());
    axis = std::max(axis, js.axisA.cross(js.axisB).norm());
  }
  const float angle = d.w.jointState(d.hinge).hingeAngle;
  std::printf("[ measured ] anchor drift %.2e m, axis %.2e rad, spin jump %.2e rad/s, angle %.3f\n",
              drift, axis, jump, angle);
  EXPECT_EQ(switches, 5);
  EXPECT_LT(drift, 5e-3f);
  EXPECT_LT(axis, 0.01f);
  EXPECT_LT(jump, 0.01f);
  // It swung: 2 s at 1 rad/s is past pi / 2, and the angle wraps into (-pi, pi].
  EXPECT_GT(std::fabs(angle), 1.5f);
}

// Limits of +-0.5 rad: a door spun at 2 rad/s bounces between them for 3 s, switching every
// 15 steps. The hinge angle never passes a limit by more than 0.05 rad (Bullet's limit is a
// soft constraint, softness 0.9, that acts once the limit is passed; the particle world's is
// projected each sub-step); both limits are reached.
TEST(Joints, HingeLimitsHoldInBothRepresentations) {
  Door d(true, 2.0f);
  float lo = 0.0f, hi = 0.0f;
  for (int s = 0; s < 180; ++s) {
    if (s > 0 && s % 15 == 0)
      d.w.requestSwitch(d.door, (s / 15) % 2 ? Representation::Particles : Representation::Rigid);
    d.w.step();
    const float a = d.w.jointState(d.hinge).hingeAngle;
    lo = std::min(lo, a);
    hi = std::max(hi, a);
  }
  std::printf("[ measured ] hinge angle in [%.4f, %.4f]\n", lo, hi);
  EXPECT_LT(hi, 0.5f + 0.05f);
  EXPECT_GT(lo, -0.5f - 0.05f);
  EXPECT_GT(hi, 0.45f);
  EXPECT_LT(lo, -0.45f);
}

// ---- fixed joints ---------------------------------------------------------------------------

// Two cubes (0.2 m, 1 and 2 kg) 4 cm apart held by a fixed joint between them, the first hung
// from the world by a ball joint at its top corner, swinging for 2 s: all rigid, all particles,
// one of each, and switching every 12 steps. They move as one: the fixed joint's anchors stay
// within 8 mm and its frames within 0.02 rad. The figure is Bullet's: its btFixedConstraint
// corrects its position error by a fraction each step under the pair's swing (measured
// 4.8 mm, 5.6e-3 rad all rigid; 0.28 mm, 1.1e-3 rad all particles; 0.06 mm one of each).
TEST(Joints, FixedJointHoldsTwoBoxesAsOneInBothRepresentations) {
  for (int mode = 0; mode < 4; ++mode) {
    HybridWorld w;
    const Representation P = Representation::Particles, R = Representation::Rigid;
    const Representation ra = mode == 1 || mode == 2 ? P : R, rb = mode == 1 ? P : R;
    const BodyId a = w.createBody(boxDef(Vec3(0.1f, 0.1f, 0.1f), 1.0f, Vec3(0, 2, 0), ra));
    const BodyId b = w.createBody(boxDef(Vec3(0.1f, 0.1f, 0.1f), 2.0f, Vec3(0.24f, 2, 0), rb));
    neverSleeps(w, a);
    neverSleeps(w, b);
    JointDef fixed;
    fixed.kind = JointKind::Fixed;
    fixed.bodyA = a;
    fixed.bodyB = b;
    fixed.anchorA = Vec3(0.12f, 0, 0);
    fixed.anchorB = Vec3(-0.12f, 0, 0);
    const JointId j = w.addJoint(fixed);
    JointDef hang;
    hang.bodyA = a;
    hang.anchorA = Vec3(-0.1f, 0.1f, 0);
    hang.anchorB = Vec3(-0.1f, 2.1f, 0);
    w.addJoint(hang);
    float drift = 0.0f, angle = 0.0f;
    for (int s = 0; s < 120; ++s) {
      if (mode == 3) cycleSwitches(w, s, 12, a, b);
      w.step();
      const JointState js = w.jointState(j);
      drift = std::max(drift, (js.anchorA - js.anchorB).norm());
      angle = std::max(angle, js.angleError);
    }
    std::printf("[ measured ] mode %d fixed joint drift %.2e m, angle %.2e rad\n", mode, drift,
                angle);
    EXPECT_LT(drift, 8e-3f) << "mode " << mode;
    EXPECT_LT(angle, 0.02f) << "mode " << mode;
    // They swung (a test that cannot fail otherwise).
    EXPECT_GT((w.centerOfMass(b) - Vec3(0.24f, 2, 0)).norm(), 0.1f) << "mode " << mode;
  }
}

// ---- ids, errors, removal -------------------------------------------------------------------

TEST(Joints, BadInputIsRefusedAndTheWorldIsUnchanged) {
  HybridWorld w;
  const BodyId a = w.createBody(boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(0, 1, 0)));
  const BodyId b = w.createBody(boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(1, 1, 0)));
  const BodyId gone = w.createBody(boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(2, 1, 0)));
  w.destroyBody(gone);
  const std::uint64_t hash = w.stateHash();
  auto refused = [&](const JointDef& d, const char* what) {
    try {
      w.addJoint(d);
      ADD_FAILURE() << "accepted: " << what;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  JointDef d;
  refused(d, "bodyA is unset");
  d.bodyA = gone;
  refused(d, "stale");
  d.bodyA = a;
  d.bodyB = a;
  refused(d, "same body");
  d.bodyB = gone;
  refused(d, "stale");
  d.bodyB = b;
  d.anchorA = Vec3(std::nanf(""), 0, 0);
  refused(d, "JointDef.anchorA");
  d.anchorA = Vec3::Zero();
  d.anchorB = Vec3(0, std::numeric_limits<float>::infinity(), 0);
  refused(d, "JointDef.anchorB");
  d.anchorB = Vec3::Zero();
  d.kind = JointKind::Hinge;
  d.axis = Vec3::Zero();
  refused(d, "JointDef.axis");
  d.axis = Vec3::UnitY();
  d.limited = true;
  d.lower = 0.5f;
  d.upper = -0.5f;
  refused(d, "JointDef.lower = 0.5");
  d.lower = -4.0f;
  refused(d, "JointDef.lower = -4");
  EXPECT_TRUE(w.joints().empty());
  EXPECT_EQ(w.stateHash(), hash);
  EXPECT_THROW(w.removeJoint(JointId{}), Error);
  EXPECT_THROW(w.jointState(JointId{}), Error);
}

// destroyBody removes the body's joints (their ids turn stale); the other body is free again:
// it falls as it would without the joint, in either representation.
TEST(Joints, DestroyingABodyRemovesItsJoints) {
  for (Representation rep : {Representation::Rigid, Representation::Particles}) {
    HybridWorld w;
    const BodyId a = w.createBody(boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(0, 2, 0), rep));
    const BodyId b = w.createBody(boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(0.24f, 2, 0)));
    JointDef d;
    d.kind = JointKind::Fixed;
    d.bodyA = a;
    d.bodyB = b;
    d.anchorA = Vec3(0.12f, 0, 0);
    d.anchorB = Vec3(-0.12f, 0, 0);
    const JointId j = w.addJoint(d);
    JointDef hang;
    hang.bodyA = a;
    hang.anchorB = Vec3(0, 2, 0);
    const JointId h = w.addJoint(hang);
    test::simulate(w, 10);
    const float y = w.centerOfMass(b).y();
    w.destroyBody(a);
    EXPECT_FALSE(w.contains(j));
    EXPECT_FALSE(w.contains(h));
    EXPECT_THROW(w.jointState(j), Error);
    EXPECT_TRUE(w.joints().empty());
    test::simulate(w, 30);
    // Free fall for 0.5 s drops it 1.2 m; held it would not have moved 1 cm.
    EXPECT_LT(w.centerOfMass(b).y(), y - 1.0f) << int(rep);
  }
}

// Two worlds built and switched alike evolve bit-identically with joints in both
// representations.
TEST(Joints, JointedWorldsAreDeterministic) {
  std::uint64_t hashes[2];
  for (std::uint64_t& hash : hashes) {
    DoublePendulum p(Representation::Rigid);
    for (int s = 0; s < 90; ++s) {
      cycleSwitches(p.w, s, 9, p.a, p.b);
      p.w.step();
    }
    hash = p.w.stateHash();
  }
  EXPECT_EQ(hashes[0], hashes[1]);
}

}  // namespace
}  // namespace chimera
