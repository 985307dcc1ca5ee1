// Continuous collision detection (hybrid/README.md, "Continuous collision detection"): small
// fast bodies and fragments are swept with their shape and stop at the time of impact, so they
// neither pass through thin static geometry nor sink a step's motion into the ground; bodies
// slow for their size integrate exactly as in Bullet.
#include "hybrid_fixtures.h"

#include <btBulletDynamicsCommon.h>

#include <limits>

namespace chimera::test {
namespace {

// Lowest point of a box body below the plane y = 0 (positive: penetration), m.
float boxDepth(const HybridWorld& w, BodyId id, const Vec3& half) {
  const Pose p = w.transform(id);
  float lowest = std::numeric_limits<float>::infinity();
  for (int k = 0; k < 8; ++k) {
    const Vec3 c((k & 1) ? half.x() : -half.x(), (k & 2) ? half.y() : -half.y(),
                 (k & 4) ? half.z() : -half.z());
    lowest = std::min(lowest, (p.position + p.orientation * c).y());
  }
  return -lowest;
}

// A 5 cm ball at 60 m/s (1 m per step, 10x its radius) at a static wall 2 cm thick, 2.5 m away.
// Without CCD it passes through (its centre ends 17 m behind the wall); with HybridSettings::
// autoCcd (the default: it moves more than its radius per step) it stops at the wall: its centre
// never goes past the wall's front face minus its radius by more than 1 cm (Bullet's margins
// and the solver's push-out are millimetres), and it ends in front of the wall.
float ballBehindWall(bool autoCcd, float* worstIntrusion) {
  HybridSettings s;
  s.gravity = Vec3::Zero();
  s.autoCcd = autoCcd;
  HybridWorld w(s);
  Pose wall;
  wall.position = Vec3(0, 0, 3.0f);
  w.addStaticBox(Vec3(1.0f, 1.0f, 0.01f), wall);
  BodyDef b;
  b.shape = bridge::ShapeDesc::sphere(0.05f);
  b.mass = 0.1f;
  b.linearVelocity = Vec3(0, 0, 60.0f);
  b.pose.position = Vec3(0, 0, 0.5f);  // at 1.5, 2.5, 3.5 m after steps 1-3: it jumps the wall
  const BodyId id = w.createBody(b);
  float worst = -1.0f;
  for (int i = 0; i < 20; ++i) {
    w.step();
    worst = std::max(worst, w.centerOfMass(id).z() - (2.99f - 0.05f));
  }
  if (worstIntrusion) *worstIntrusion = worst;
  return w.centerOfMass(id).z() - 3.01f;
}

TEST(Ccd, SmallFastBallDoesNotPassThroughAThinWall) {
  EXPECT_GT(ballBehindWall(false, nullptr), 1.0f) << "without CCD the ball tunnels";
  float intrusion = 0;
  EXPECT_LT(ballBehindWall(true, &intrusion), -0.05f) << "in front of the wall";
  std::printf("[ ccd ] ball into the wall by %.4f m\n", intrusion);
  EXPECT_LT(intrusion, 0.01f);
}

// The drop scene's box (0.5 m, tilted 25 degrees, 2 m up) lands on a corner at 5.6 m/s and tips
// onto a face. Without CCD (autoCcd off: Bullet's own contacts) the face slaps down 35 mm into
// the ground (the swinging corner moves faster than Bullet's 2 cm contact threshold per step;
// measured 35.2 mm); with BodyDef::ccd the plane impacts are met within the step: measured
// 0.0 mm, bound 1 cm (issue 9). Restitution is kept: with e = 0.6 it rebounds at least as high as
// without CCD (measured 0.430 vs 0.350 m above its resting height: the slap becomes an impact
// with the box's restitution instead of the split impulse's push-out) and below e^2 h = 0.63 m
// (a flat Newton impact's apex: no energy made). An untilted 0.4 m box dropped 1 m
// (SameMaterial's) rebounds with CCD to its apex without within 5 % at e = 0.6 and 0.9 (measured
// 0.351 vs 0.349 and 0.795 vs 0.802 m; e^2 h = 0.36 and 0.81): a swept landing keeps e, the lesson
// of the lost attempt (predictive contacts took the rebound to 0.14 / 0.30 m).
struct Drop {
  float worstDepth = 0, apex = 0;
};
Drop dropBox(bool ccd, float e, bool tilted = true) {
  // Without CCD: Bullet's own contacts (no plane impacts met at their time of impact either).
  HybridSettings settings;
  settings.autoCcd = ccd;
  HybridWorld w(settings);
  w.addStaticPlane(Vec3::UnitY(), 0.0f, Material{1.0f, 1.0f});
  const Vec3 half = Vec3::Constant(tilted ? 0.25f : 0.2f);
  BodyDef d = boxDef(half, 2.0f, Vec3(0, tilted ? 2.0f : 1.2f, 0));
  if (tilted) d.pose.orientation = Quat(Eigen::AngleAxisf(0.436f, Vec3(1, 0, 1).normalized()));
  d.material = Material{0.6f, e};
  d.ccd = ccd;
  const BodyId id = w.createBody(d);
  Drop r;
  bool bounced = false;
  for (int s = 0; s < 150; ++s) {
    w.step();
    r.worstDepth = std::max(r.worstDepth, boxDepth(w, id, half));
    const float vy = w.linearVelocity(id).y();
    if (!bounced && vy > 0.05f) bounced = true;
    if (bounced) r.apex = std::max(r.apex, w.centerOfMass(id).y() - half.y());
    if (bounced && vy < -0.05f) break;
  }
  return r;
}

TEST(Ccd, CcdBoxLandsWithoutSinkingAndKeepsItsRestitution) {
  const Drop plain = dropBox(false, 0.6f), swept = dropBox(true, 0.6f);
  std::printf("[ ccd ] drop: depth %.4f m without CCD, %.4f m with; apex %.4f vs %.4f m\n",
              plain.worstDepth, swept.worstDepth, plain.apex, swept.apex);
  EXPECT_GT(plain.worstDepth, 0.02f) << "without CCD the box slaps into the ground";
  EXPECT_LT(swept.worstDepth, 0.01f);
  EXPECT_GE(swept.apex, plain.apex);
  EXPECT_LT(swept.apex, 0.36f * 1.75f);
  for (float e : {0.6f, 0.9f}) {
    const Drop a = dropBox(false, e, false), b = dropBox(true, e, false);
    std::printf("[ ccd ] flat drop e %.1f: apex %.4f without CCD, %.4f with (e^2 h %.3f)\n", e,
                a.apex, b.apex, e * e);
    EXPECT_NEAR(b.apex / a.apex, 1.0f, 0.05f) << "e " << e;
  }
}

// A brick thrown spinning at the ground (2 m/s down, 6 m/s along it, 12 rad/s about a tilted
// axis) lands on a corner, tumbles and slides on. It already touches the ground when its next
// corner swings down, so the sweep (which ignores the contacts a motion starts in) cannot stop
// it; the plane impact within the step does. Measured: 72 mm deep with autoCcd off (Bullet's own
// contacts), 2.0 mm with BodyDef::ccd (bound 2.5 mm: the 2 mm allowance and float rounding). The
// impacts add no energy: their impulses (restitution <= 1, friction at most mu times the normal
// impulse) only take it out. The largest rise of kinetic plus potential energy from one step to
// the next, which Bullet's own contacts make: 13.6 mJ without CCD, 5.6 mJ with it (the push-out
// of what the solver pushed below 2 mm); bound 10 mJ (0.1 % of the brick's 9.8 J).
struct Tumble {
  float worstDepth = 0.0f;
  double worstRise = 0.0;
};
Tumble tumbleBrick(bool ccd) {
  HybridSettings settings;
  settings.autoCcd = ccd;
  HybridWorld w(settings);
  w.addStaticPlane(Vec3::UnitY(), 0.0f, Material{1.0f, 1.0f});
  const Vec3 half(0.2f, 0.1f, 0.1f);
  BodyDef d = boxDef(half, 2.0f, Vec3(0, 0.5f, 0));
  d.material = Material{0.5f, 0.3f};
  d.linearVelocity = Vec3(0, -2.0f, 6.0f);
  d.angularVelocity = 12.0f * Vec3(1, 2, -1).normalized();
  d.ccd = ccd;
  const BodyId id = w.createBody(d);
  auto energy = [&] {
    return w.kineticEnergy(id) - double(w.mass(id)) * w.settings().gravity.dot(w.centerOfMass(id));
  };
  Tumble t;
  double before = energy();
  for (int s = 0; s < 120; ++s) {
    w.step();
    t.worstDepth = std::max(t.worstDepth, boxDepth(w, id, half));
    const double now = energy();
    t.worstRise = std::max(t.worstRise, now - before);
    before = now;
  }
  return t;
}

TEST(Ccd, TumblingBodyMeetsThePlaneWithinTheStep) {
  const Tumble plain = tumbleBrick(false), swept = tumbleBrick(true);
  std::printf("[ ccd ] tumble: depth %.4f m without CCD, %.4f m with; rise %.4f vs %.4f J\n",
              plain.worstDepth, swept.worstDepth, plain.worstRise, swept.worstRise);
  EXPECT_GT(plain.worstDepth, 0.01f) << "without CCD a swinging corner goes deep";
  EXPECT_LT(swept.worstDepth, 0.0025f);
  EXPECT_LT(swept.worstRise, 0.01);
}

// Bodies slow for their size get no sweep: the 0.4 m box dropped 1 m (7 cm per step, below its
// 0.2 m inner radius) has no CCD threshold met, so it integrates as in plain Bullet (the rigid
// parity test holds that bit for bit); BodyDef::ccd and fragments set Bullet's CCD fields.
TEST(Ccd, ThresholdsFollowTheBodysSizeAndTheSwitch) {
  HybridWorld w;
  const BodyId plain = w.createBody(boxDef(Vec3::Constant(0.2f), 2.0f, Vec3(0, 1, 0)));
  BodyDef d = boxDef(Vec3::Constant(0.2f), 2.0f, Vec3(2, 1, 0));
  d.ccd = true;
  const BodyId swept = w.createBody(d);
  EXPECT_FLOAT_EQ(w.bulletBody(plain)->getCcdMotionThreshold(), 0.2f) << "auto: inner radius";
  EXPECT_FLOAT_EQ(w.bulletBody(swept)->getCcdMotionThreshold(), HybridSettings{}.ccdMotion);
  EXPECT_FLOAT_EQ(w.bulletBody(swept)->getCcdSweptSphereRadius(), 0.2f);
  HybridSettings off;
  off.autoCcd = false;
  HybridWorld w2(off);
  EXPECT_EQ(w2.bulletBody(w2.createBody(boxDef(Vec3::Constant(0.2f), 2.0f, Vec3(0, 1, 0))))
                ->getCcdMotionThreshold(),
            0.0f);
  HybridSettings bad;
  bad.ccdMotion = 0.0f;
  EXPECT_THROW(HybridWorld{bad}, Error);
}

// Fragments of a fracture are swept always: each fragment's Bullet body has the ccdMotion
// threshold (or its inner radius, when smaller).
TEST(Ccd, FragmentsAreSwept) {
  HybridSettings s;
  s.gravity = Vec3::Zero();
  HybridWorld w(s);
  w.createBody(breakableSlab(4.0f, Vec3::Zero()));
  BodyDef p = boxDef(Vec3::Constant(0.1f), 2.0f, Vec3(0.05f, 0.05f, -1.0f));
  p.shape = bridge::ShapeDesc::sphere(0.1f);
  p.linearVelocity = Vec3(0, 0, 20.0f);
  w.createBody(p);
  std::vector<BodyId> fragments;
  for (int i = 0; i < 120 && fragments.empty(); ++i)
    for (const FractureEvent& e : w.step().fractures)
      fragments.insert(fragments.end(), e.fragments.begin(), e.fragments.end());
  ASSERT_FALSE(fragments.empty());
  for (BodyId f : fragments) {
    const btRigidBody* b = w.bulletBody(f);
    EXPECT_GT(b->getCcdMotionThreshold(), 0.0f);
    EXPECT_LE(b->getCcdMotionThreshold(), HybridSettings{}.ccdMotion);
  }
}

}  // namespace
}  // namespace chimera::test
