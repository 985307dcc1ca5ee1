// Contact summaries (WorldSettings::contactSummaries) and sensors as physics: the impulse a
// resting cluster receives is its weight times dt, a head-on collision's summed impulse is the
// momentum the groups exchanged, and a sensor reports an overlap without changing the motion.
#include <gtest/gtest.h>

#include <cmath>

#include "pbd_fixtures.h"

namespace chimera::pbd {
namespace {

using test::cube;

constexpr float kDt = 1.0f / 60.0f;

WorldSettings summarising(const Vec3& g = Vec3(0.0f, -9.81f, 0.0f)) {
  WorldSettings s;
  s.gravity = g;
  s.contactSummaries = true;
  return s;
}

// A 2 kg cluster resting on the ground: one summary (group, collider) per step whose normal
// impulse is m g dt (the ground cancels gravity's impulse), its normal +y, its point on the
// ground, its contact count the bottom layer (9 particles). Tolerance 1 % of m g dt: the
// resting cluster still rocks at the 1e-4 m/s level (Restitution.RestingClusterStaysQuiet),
// i.e. 1e-4 * 2 kg = 2e-4 N s per step, 0.6 % of m g dt = 0.327 N s.
TEST(ContactSummaries, RestingClusterReceivesItsWeightTimesDt) {
  ParticleWorld world(summarising());
  const ColliderHandle ground = world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f));
  const float r = 0.05f, mass = 2.0f;
  const GroupHandle g = world.addGroup(cube(3, r, Vec3(0, 3 * r, 0), mass));
  for (int s = 0; s < 60; ++s) world.step(kDt);
  for (int s = 0; s < 30; ++s) {
    const StepReport& rep = world.step(kDt);
    ASSERT_EQ(rep.contacts.size(), 1u);
    const ContactSummary& c = rep.contacts[0];
    EXPECT_EQ(c.group, g);
    EXPECT_EQ(c.kind, ContactOther::Collider);
    EXPECT_EQ(c.collider, ground);
    EXPECT_FALSE(c.sensor);
    EXPECT_NEAR(c.normalImpulse, mass * 9.81f * kDt, 0.01f * mass * 9.81f * kDt);
    EXPECT_NEAR(c.normal.y(), 1.0f, 1e-6f);
    // The deepest point is on a bottom particle's surface, at the ground within its depth.
    EXPECT_NEAR(c.point.y(), 0.0f, 1e-3f);
    EXPECT_LT(c.depth, 1e-3f);  // resting contacts sit within the solver's slop
    EXPECT_EQ(c.contacts, 9u);
  }
}

// Two groups colliding head on in zero gravity: the summary of their pair over the whole
// collision adds up to the momentum each received (contacts are the only impulses), within
// 1e-4 of it relative (float sums over ~10^2 contact impulses).
TEST(ContactSummaries, HeadOnCollisionImpulseIsTheMomentumExchanged) {
  ParticleWorld world(summarising(Vec3::Zero()));
  const GroupHandle a =
      world.addGroup(cube(3, 0.05f, Vec3(-0.3f, 0, 0), 1.0f, 1.0f, Vec3(2, 0, 0)));
  const GroupHandle b =
      world.addGroup(cube(3, 0.05f, Vec3(0.3f, 0, 0), 3.0f, 1.0f, Vec3(-1, 0, 0)));
  const Vec3 pa0 = world.linearMomentum(a);
  Vec3 summed = Vec3::Zero();  // impulse on a, along the reported normals
  int touching = 0;
  for (int i = 0; i < 60; ++i) {
    const StepReport& rep = world.step(kDt);
    for (const ContactSummary& c : rep.contacts) {
      ASSERT_EQ(c.kind, ContactOther::Group);
      EXPECT_EQ(c.group, a);  // added first: it leads the pair
      EXPECT_EQ(c.otherGroup, b);
      EXPECT_GT(c.contacts, 0u);
      summed += c.normalImpulse * c.normal;
      ++touching;
    }
  }
  EXPECT_GT(touching, 0);
  const Vec3 dp = world.linearMomentum(a) - pa0;
  EXPECT_LT(dp.x(), -1.0f);  // they collided: a was pushed back by more than 1 N s
  // Head on along x: the contact normals are along x, so no friction acts and the normal
  // impulses are all the momentum a received.
  EXPECT_NEAR(summed.x(), dp.x(), 1e-4f * std::fabs(dp.x()));
}

// A cluster falling through a sensor box: reported as a sensor overlap in the steps it
// overlaps it, and its particles move exactly (bit for bit) as its twin's in a world without
// the sensor.
TEST(ContactSummaries, SensorReportsOverlapAndDoesNotTouch) {
  ParticleWorld world(summarising()), twin(summarising());
  Collider box = Collider::box(Vec3(0.5f, 0.1f, 0.5f), Pose{Vec3(0, 1.0f, 0), Quat::Identity()});
  box.sensor = true;
  const ColliderHandle sensor = world.addCollider(box);
  const GroupHandle g = world.addGroup(cube(3, 0.05f, Vec3(0, 2.0f, 0), 1.0f));
  const GroupHandle t = twin.addGroup(cube(3, 0.05f, Vec3(0, 2.0f, 0), 1.0f));
  int overlapping = 0;
  for (int s = 0; s < 40; ++s) {
    const StepReport& rep = world.step(kDt);
    twin.step(kDt);
    const std::span<const Vec3> x = world.positions(g), xt = twin.positions(t);
    for (std::size_t i = 0; i < x.size(); ++i) ASSERT_EQ(x[i], xt[i]) << "step " << s;
    // Overlap of the sensor slab [0.9, 1.1] m by a particle sphere of the cube.
    float lowest = 1e9f, highest = -1e9f;
    for (const Vec3& p : x) {
      lowest = std::min(lowest, p.y() - 0.05f);
      highest = std::max(highest, p.y() + 0.05f);
    }
    const bool inside = lowest < 1.1f && highest > 0.9f;
    ASSERT_EQ(rep.contacts.size(), inside ? 1u : 0u) << "step " << s;
    if (inside) {
      ++overlapping;
      const ContactSummary& c = rep.contacts[0];
      EXPECT_TRUE(c.sensor);
      EXPECT_EQ(c.collider, sensor);
      EXPECT_EQ(c.normalImpulse, 0.0f);
      EXPECT_GT(c.depth, 0.0f);
    }
    EXPECT_EQ(world.contactCount(g), 0u);  // no contact was solved
  }
  EXPECT_GT(overlapping, 0);
}

// A sensor group passing through a solid one: both keep their velocities (no response), and
// the pair is reported as a sensor overlap.
TEST(ContactSummaries, SensorGroupPassesThroughAnotherGroup) {
  ParticleWorld world(summarising(Vec3::Zero()));
  GroupDef ghost = cube(3, 0.05f, Vec3(-0.4f, 0, 0), 1.0f, 1.0f, Vec3(2, 0, 0));
  ghost.sensor = true;
  const GroupHandle a = world.addGroup(ghost);
  const GroupHandle b =
      world.addGroup(cube(3, 0.05f, Vec3(0.4f, 0, 0), 1.0f, 1.0f, Vec3(-2, 0, 0)));
  int overlapping = 0;
  for (int s = 0; s < 30; ++s) {
    const StepReport& rep = world.step(kDt);
    for (const ContactSummary& c : rep.contacts) {
      EXPECT_TRUE(c.sensor);
      EXPECT_EQ(c.group, a);
      EXPECT_EQ(c.otherGroup, b);
      ++overlapping;
    }
  }
  EXPECT_GT(overlapping, 0);
  // Free flight of rigid clusters keeps momentum to rounding (1e-5 relative, as the head-on
  // test's bound).
  EXPECT_NEAR(world.linearMomentum(a).x(), 2.0f, 2e-5f);
  EXPECT_NEAR(world.linearMomentum(b).x(), -2.0f, 2e-5f);
}

// Off by default: no summaries.
TEST(ContactSummaries, OffByDefault) {
  ParticleWorld world;
  world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f));
  world.addGroup(cube(3, 0.05f, Vec3(0, 0.15f, 0), 1.0f));
  EXPECT_TRUE(world.step(kDt).contacts.empty());
}

}  // namespace
}  // namespace chimera::pbd
