// Kinematic bodies: moved only by setKinematicTarget, pushing rigid and particle bodies alike,
// never pushed, never switched.
#include "hybrid_fixtures.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace chimera {
namespace {

using test::boxDef;

BodyDef kinematicBox(const Vec3& half, const Vec3& at) {
  BodyDef d = boxDef(half, 10.0f, at);
  d.motion = Motion::Kinematic;
  return d;
}

// A paddle sweeping along x at 1.5 m/s through a row of boxes, rigid and particles
// alternately: it follows its targets exactly, keeps its height and depth (never pushed), and
// every box ends up in front of it, pushed along.
TEST(Kinematic, PaddleSweepsAPileOfMixedRepresentations) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  std::vector<BodyId> pile;
  std::vector<float> startX;
  for (int i = 0; i < 6; ++i) {
    const Vec3 at(-0.6f + 0.45f * float(i), 0.2f, 0.0f);
    pile.push_back(w.createBody(boxDef(Vec3::Constant(0.2f), 1.0f, at,
                                       i % 2 ? Representation::Particles : Representation::Rigid)));
    startX.push_back(at.x());
  }
  const Vec3 start(-1.5f, 0.3f, 0.0f);
  const BodyId paddle = w.createBody(kinematicBox(Vec3(0.1f, 0.3f, 1.0f), start));
  const float speed = 1.5f, dt = w.settings().fixedDt;
  for (int s = 1; s <= 120; ++s) {
    Pose target;
    target.position = start + Vec3(speed * dt * float(s), 0, 0);
    w.setKinematicTarget(paddle, target);
    w.step();
    const Pose now = w.transform(paddle);
    // Exactly where it was sent: Bullet stores the transform it was given.
    ASSERT_EQ(now.position, target.position) << "step " << s;
    // Bullet's velocity from the motion over the step, (x1 - x0) / dt in float.
    ASSERT_NEAR(w.linearVelocity(paddle).x(), speed, 1e-3f) << "step " << s;
    ASSERT_EQ(w.representation(paddle), Representation::Rigid);
  }
  const float front = w.transform(paddle).position.x() + 0.1f;  // 1.6 m
  for (std::size_t i = 0; i < pile.size(); ++i) {
    const Aabb b = w.bounds(pile[i]);
    // In front of the paddle, up to the contacts' slop and Bullet's margin (1 cm).
    EXPECT_GT(b.min.x(), front - 0.01f) << "box " << i;
    // Every box was pushed (the last one starts at 1.65, 5 cm ahead of the final front).
    EXPECT_GT(w.centerOfMass(pile[i]).x(), startX[i] + 0.1f) << "box " << i;
    EXPECT_EQ(w.representation(pile[i]), i % 2 ? Representation::Particles : Representation::Rigid);
  }
}

// A platform moving horizontally carries a resting cluster by friction: once the platform
// moves at constant speed, the cluster's velocity matches it.
TEST(Kinematic, MovingPlatformCarriesARestingCluster) {
  HybridWorld w;
  BodyDef pd = kinematicBox(Vec3(2.0f, 0.1f, 1.0f), Vec3(0, 0.5f, 0));
  pd.material.friction = 0.8f;
  const BodyId platform = w.createBody(pd);
  BodyDef cd = boxDef(Vec3::Constant(0.2f), 1.0f, Vec3(0, 0.6f + 0.2f + 0.005f, 0),
                      Representation::Particles);
  cd.material.friction = 0.8f;
  const BodyId cluster = w.createBody(cd);
  const float dt = w.settings().fixedDt;
  Pose p;
  p.position = Vec3(0, 0.5f, 0);
  // 0.5 s at rest (the cluster settles), then 1 m/s^2 up to 0.5 m/s (friction needs a = 1,
  // below mu g = 7.8 m/s^2: no slip), then 1.5 s at constant speed.
  float v = 0.0f, worst = 0.0f;
  for (int s = 0; s < 180; ++s) {
    if (s >= 30) v = std::min(0.5f, v + 1.0f * dt);
    p.position.x() += v * dt;
    w.setKinematicTarget(platform, p);
    w.step();
    if (s >= 120) {  // 1 s after the ramp ended
      const float dv = std::fabs(w.linearVelocity(cluster).x() - v);
      worst = std::max(worst, dv);
    }
  }
  std::printf("[ measured ] cluster vs platform speed, last second: largest difference %.2e m/s\n",
              worst);
  // Static friction holds the particles to the proxy's surface velocity (the kinematic proxy
  // moves with Bullet's velocity from the motion); 2 % of the platform's 0.5 m/s is asked, which
  // a slipping contact (kinetic friction would leave it behind by ~mu g dt = 0.13 m/s per step
  // of slip) could not meet.
  EXPECT_LT(worst, 0.01f);
  // It rode along (0.5 m/s for ~1.25 s plus the ramp) and stayed on top.
  EXPECT_GT(w.centerOfMass(cluster).x(), 0.6f);
  EXPECT_NEAR(w.bounds(cluster).min.y(), 0.6f, 0.02f);
  EXPECT_NEAR(w.centerOfMass(cluster).x() - p.position.x(), 0.0f, 0.05f);
}

TEST(Kinematic, CannotSwitchOrBePushedAndRefusesBadInput) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  BodyDef kd = kinematicBox(Vec3::Constant(0.5f), Vec3(0, 2, 0));
  kd.policies.regionOfInterest = true;
  kd.policies.impact.enabled = true;
  const BodyId k = w.createBody(kd);
  BodyDef dd = boxDef(Vec3::Constant(0.5f), 1, Vec3(3, 1, 0));
  dd.policies.regionOfInterest = true;
  const BodyId dynamic = w.createBody(dd);
  Aabb everywhere{Vec3::Constant(-100), Vec3::Constant(100)};
  w.setRegionsOfInterest(std::span<const Aabb>(&everywhere, 1));
  const std::uint64_t before = w.stateHash();
  EXPECT_THROW(w.requestSwitch(k, Representation::Particles), Error);
  EXPECT_FALSE(w.switchPending(k));
  EXPECT_THROW(w.setKinematicTarget(dynamic, Pose{}), Error);
  Pose bad;
  bad.position = Vec3(std::nanf(""), 0, 0);
  EXPECT_THROW(w.setKinematicTarget(k, bad), Error);
  Pose skew;
  skew.orientation = Quat(2, 0, 0, 0);
  EXPECT_THROW(w.setKinematicTarget(k, skew), Error);
  EXPECT_THROW(w.applyImpulse(k, Vec3::UnitY(), Vec3::Zero()), Error);
  EXPECT_THROW(w.setVelocity(k, Vec3::UnitY(), Vec3::Zero()), Error);
  EXPECT_THROW(w.setKinematicTarget(BodyId{}, Pose{}), Error);
  BodyDef asParticles = kd;
  asParticles.representation = Representation::Particles;
  EXPECT_THROW(w.createBody(asParticles), Error);
  EXPECT_EQ(w.stateHash(), before);
  // Gravity and the region-of-interest policy leave it alone; the dynamic box falls and
  // switches.
  test::simulate(w, 30);
  EXPECT_EQ(w.representation(k), Representation::Rigid);
  EXPECT_EQ(w.transform(k).position, Vec3(0, 2, 0));
  EXPECT_EQ(w.linearVelocity(k), Vec3::Zero());
  EXPECT_EQ(w.representation(dynamic), Representation::Particles);
  EXPECT_FLOAT_EQ(w.mass(k), 10.0f);  // the nominal mass
}

// A rigid box dropped on a kinematic slab rests on it; the slab does not move.
TEST(Kinematic, IsNeverPushed) {
  for (Representation rep : {Representation::Rigid, Representation::Particles}) {
    HybridWorld w;
    const BodyId slab = w.createBody(kinematicBox(Vec3(1, 0.1f, 1), Vec3(0, 0.5f, 0)));
    const BodyId box = w.createBody(boxDef(Vec3::Constant(0.2f), 50.0f, Vec3(0, 1.5f, 0), rep));
    test::simulate(w, 90);
    EXPECT_EQ(w.transform(slab).position, Vec3(0, 0.5f, 0));
    // Resting on it: bottom at 0.6 within the contact slop and margins.
    EXPECT_NEAR(w.bounds(box).min.y(), 0.6f, 0.02f);
  }
}

}  // namespace
}  // namespace chimera
