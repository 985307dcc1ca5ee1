// Contact events as physics: a resting box reports Begin once and then its weight times dt every
// step, in both representations and across switches; a bouncing ball gives a Begin / End pair
// at each bounce, at the times of the analytic bounces; sensors report a body falling through
// them without changing its motion; stacks report the upper body's weight in every pair of
// representations (rigid-rigid from Bullet, particle-rigid through proxies, particle-particle).
#include "hybrid_fixtures.h"

#include <cmath>
#include <vector>

namespace chimera::test {
namespace {

constexpr float kG = 9.81f;
constexpr float kDt = 1.0f / 60.0f;

// The events of one step that name the pair (a, b) or (a, static s), in either order.
std::vector<ContactEvent> eventsOf(const HybridStepReport& r, BodyId a, BodyId b, StaticId s = {}) {
  std::vector<ContactEvent> out;
  for (const ContactEvent& e : r.contacts) {
    const bool withStatic = s.isSet() && e.a == a && e.staticId == s;
    const bool withBody = b.isSet() && ((e.a == a && e.b == b) || (e.a == b && e.b == a));
    if (withStatic || withBody) out.push_back(e);
  }
  return out;
}

const char* name(Representation r) {
  return r == Representation::Rigid ? "rigid" : "particles";
}

// A 2 kg box lowered 1 cm onto the ground: one Begin, then Persist every step, never End; once
// settled (the last second of three) each step's normal impulse is m g dt = 0.327 N s, and so
// is the vertical component of the whole contact impulse. Tolerance 0.1 % in both
// representations: a settled body's momentum changes by less than that per step (measured:
// 3e-6 rigid, 4e-6 particles relative), so its contacts take gravity's impulse.
TEST(ContactEvents, RestingBoxBeginsOnceThenCarriesItsWeightInBothRepresentations) {
  for (Representation rep : {Representation::Rigid, Representation::Particles}) {
    HybridWorld world;
    const StaticId ground = world.addStaticPlane(Vec3::UnitY(), 0.0f);
    const float m = 2.0f;
    const BodyId box = world.createBody(boxDef(Vec3::Constant(0.2f), m, Vec3(0, 0.21f, 0), rep));
    int begins = 0, ends = 0, persists = 0;
    for (int s = 0; s < 180; ++s) {
      const std::vector<ContactEvent> ev = eventsOf(world.step(), box, {}, ground);
      ASSERT_LE(ev.size(), 1u) << name(rep) << " step " << s;
      if (ev.empty()) {
        EXPECT_EQ(begins, 0) << name(rep) << ": the contact lapsed at step " << s;
        continue;
      }
      const ContactEvent& e = ev[0];
      EXPECT_EQ(e.repA, rep);
      EXPECT_FALSE(e.sensor);
      begins += e.phase == ContactPhase::Begin;
      ends += e.phase == ContactPhase::End;
      persists += e.phase == ContactPhase::Persist;
      if (s >= 120) {
        ASSERT_EQ(e.phase, ContactPhase::Persist);
        const float tol = 1e-3f * m * kG * kDt;
        EXPECT_NEAR(e.normalImpulse, m * kG * kDt, tol) << name(rep) << " step " << s;
        EXPECT_NEAR(e.impulse.y(), m * kG * kDt, tol) << name(rep) << " step " << s;
        EXPECT_NEAR(e.normal.y(), 1.0f, 1e-4f);
        EXPECT_NEAR(e.point.y(), 0.0f, 0.01f);  // on the ground, within the contact slop
        EXPECT_GT(e.contacts, rep == Representation::Rigid ? 3u : 8u);  // 4 corners / a face
      }
    }
    EXPECT_EQ(begins, 1) << name(rep);
    EXPECT_EQ(ends, 0) << name(rep);
    EXPECT_GT(persists, 150) << name(rep);
  }
}

// The same box switched to particles and back while it rests: the pair persists through both
// switches (no End, no second Begin), and every step's impulse stays m g dt within 1 %, and
// within 2 % in the two steps after each switch (a switched body settles into its new
// representation's contact; measured at most 0.52 %, in the first step back to rigid).
TEST(ContactEvents, ASwitchKeepsTheContact) {
  HybridWorld world;
  const StaticId ground = world.addStaticPlane(Vec3::UnitY(), 0.0f);
  const float m = 2.0f;
  const BodyId box = world.createBody(boxDef(Vec3::Constant(0.2f), m, Vec3(0, 0.2f, 0)));
  simulate(world, 60);
  int begins = 0, ends = 0;
  for (int s = 0; s < 240; ++s) {
    if (s == 30) world.requestSwitch(box, Representation::Particles);
    if (s == 150) world.requestSwitch(box, Representation::Rigid);
    const std::vector<ContactEvent> ev = eventsOf(world.step(), box, {}, ground);
    ASSERT_EQ(ev.size(), 1u) << "step " << s;
    const ContactEvent& e = ev[0];
    begins += e.phase == ContactPhase::Begin;
    ends += e.phase == ContactPhase::End;
    EXPECT_EQ(e.repA, s >= 30 && s < 150 ? Representation::Particles : Representation::Rigid);
    const bool switching = s == 30 || s == 31 || s == 150 || s == 151;
    EXPECT_NEAR(e.normalImpulse, m * kG * kDt, (switching ? 0.02f : 0.01f) * m * kG * kDt)
        << "step " << s;
  }
  EXPECT_EQ(begins, 0);
  EXPECT_EQ(ends, 0);
}

// A ball (r = 0.1 m, e = 0.8 on a ground of e = 1: product 0.8) dropped from 1 m. Analytic
// bounces: first at t1 = sqrt(2 h / g) with h = 0.9 m, then every 2 e^k v1 / g. Each Begin comes
// in the step of an analytic bounce (within one step, and two for the second: Bullet's discrete
// contact lands up to a step late), while the ball moves down; each End follows its Begin
// within a few steps, while it moves up.
TEST(ContactEvents, BouncingBallBeginsAndEndsAtEachBounce) {
  for (Representation rep : {Representation::Rigid, Representation::Particles}) {
    HybridWorld world;
    const StaticId ground = world.addStaticPlane(Vec3::UnitY(), 0.0f, Material{0.5f, 1.0f});
    BodyDef d;
    d.shape = bridge::ShapeDesc::sphere(0.1f);
    d.mass = 1.0f;
    d.material = Material{0.5f, 0.8f};
    d.pose.position = Vec3(0, 1.0f, 0);
    d.representation = rep;
    const BodyId ball = world.createBody(d);
    std::vector<int> beginSteps, endSteps;
    for (int s = 0; s < 150; ++s) {
      const float vBefore = world.linearVelocity(ball).y();
      for (const ContactEvent& e : eventsOf(world.step(), ball, {}, ground)) {
        if (e.phase == ContactPhase::Begin) {
          beginSteps.push_back(s);
          EXPECT_LT(vBefore, 0.0f) << name(rep) << ": Begin while moving down";
        }
        if (e.phase == ContactPhase::End) {
          endSteps.push_back(s);
          EXPECT_GT(world.linearVelocity(ball).y(), 0.0f) << name(rep) << ": End moving up";
        }
      }
    }
    // Two full bounces in 2.5 s: 0.43 s, then +1.37 s (e v1 = 3.36 m/s up and down).
    ASSERT_GE(beginSteps.size(), 2u) << name(rep);
    ASSERT_GE(endSteps.size(), 2u) << name(rep);
    const double t1 = std::sqrt(2.0 * 0.9 / kG), v1 = kG * t1;
    const double t2 = t1 + 2.0 * 0.8 * v1 / kG;
    EXPECT_NEAR(beginSteps[0] * kDt, t1, 1.5 * kDt) << name(rep);
    // The particle ball's rebound is e within 5 % (the rebound tests): 5 % of 1.37 s is 4 steps.
    EXPECT_NEAR(beginSteps[1] * kDt, t2, (rep == Representation::Rigid ? 2.5 : 5.0) * kDt)
        << name(rep);
    for (std::size_t k = 0; k < 2; ++k) {
      EXPECT_GT(endSteps[k], beginSteps[k]) << name(rep);
      EXPECT_LE(endSteps[k], beginSteps[k] + 3) << name(rep);  // a bounce lasts a step or two
      if (k + 1 < beginSteps.size()) {
        EXPECT_LT(endSteps[k], beginSteps[k + 1]) << name(rep);
      }
    }
  }
}

// A box falling through a static sensor slab (y in [0.9, 1.1] m): Begin as it enters, Persist
// while inside, End after it leaves, all flagged as sensor with no impulse; its velocity is
// exactly (bit for bit) its twin's in a world without the sensor, in both representations.
TEST(ContactEvents, SensorVolumeReportsAFallingBodyAndDoesNotSlowIt) {
  for (Representation rep : {Representation::Rigid, Representation::Particles}) {
    HybridWorld world, twin;
    const StaticId sensor =
        world.addStaticBox(Vec3(1.0f, 0.1f, 1.0f), Pose{Vec3(0, 1.0f, 0), Quat::Identity()}, {}, {},
                           /*sensor=*/true);
    const BodyDef d = boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(0, 2.0f, 0), rep);
    const BodyId box = world.createBody(d);
    const BodyId boxTwin = twin.createBody(d);
    int begin = -1, end = -1, persists = 0;
    for (int s = 0; s < 50; ++s) {
      const std::vector<ContactEvent> ev = eventsOf(world.step(), box, {}, sensor);
      twin.step();
      ASSERT_EQ(world.linearVelocity(box), twin.linearVelocity(boxTwin)) << name(rep) << " " << s;
      ASSERT_EQ(world.centerOfMass(box), twin.centerOfMass(boxTwin)) << name(rep) << " " << s;
      for (const ContactEvent& e : ev) {
        EXPECT_TRUE(e.sensor);
        EXPECT_EQ(e.normalImpulse, 0.0f);
        if (e.phase == ContactPhase::Begin) begin = s;
        if (e.phase == ContactPhase::Persist) ++persists;
        if (e.phase == ContactPhase::End) end = s;
      }
    }
    // Free fall from 2 m: the box's bottom (1.9 m) reaches the slab's top (1.1 m) at
    // t = sqrt(2 * 0.8 / g) = 0.40 s (step 24), its top (2.1 m - 0.1 m... 1.1 + 0.2 = 2.0 m of
    // fall to pass 0.9 m) leaves at sqrt(2 * 1.2 / g) = 0.49 s (step 29). Within two steps:
    // contact margins of a step's travel (0.08 m at 4.8 m/s) and particle radii.
    EXPECT_NEAR(begin, 24, 2) << name(rep);
    EXPECT_NEAR(end, 30, 2) << name(rep);
    EXPECT_EQ(persists, end - begin - 1) << name(rep);
    // The free fall itself: v = -g t to float rounding (Bullet's v += g dt per step: 50 float
    // additions; the particles' exact predictor and the g dt / 2 convention aside).
    EXPECT_NEAR(world.linearVelocity(box).y(), -kG * 50 * kDt, 0.5f * kG * kDt) << name(rep);
  }
}

// A sensor body (BodyDef::sensor) dropped on the ground passes through it, reporting the
// ground as a sensor overlap, and falls exactly as its twin in a world without ground.
TEST(ContactEvents, SensorBodyPassesThroughTheGroundAndReportsIt) {
  for (Representation rep : {Representation::Rigid, Representation::Particles}) {
    HybridWorld world, twin;
    const StaticId ground = world.addStaticPlane(Vec3::UnitY(), 0.0f);
    BodyDef d = boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(0, 0.5f, 0), rep);
    d.sensor = true;
    const BodyId box = world.createBody(d);
    const BodyId boxTwin = twin.createBody(d);
    int overlaps = 0;
    for (int s = 0; s < 40; ++s) {
      for (const ContactEvent& e : eventsOf(world.step(), box, {}, ground)) {
        EXPECT_TRUE(e.sensor);
        EXPECT_EQ(e.normalImpulse, 0.0f);
        overlaps += e.phase != ContactPhase::End;
      }
      twin.step();
      ASSERT_EQ(world.linearVelocity(box), twin.linearVelocity(boxTwin)) << name(rep) << " " << s;
    }
    EXPECT_GT(overlaps, 0) << name(rep);
    EXPECT_LT(world.centerOfMass(box).y(), -1.0f) << name(rep);  // through the ground
  }
}

// A 1 kg box resting on a 3 kg box on the ground, for every pair of representations: the pair
// persists and its whole contact impulse (normal and friction) carries the upper box's weight,
// m g dt = 0.164 N s per settled step on average over the last second (tolerance 1 %: the boxes
// are at rest, their momentum changes by less; measured within 2e-5 in all four cases; the
// scalar normal impulse alone is 1.04 m g dt between two lattices, whose diagonal contacts
// share the load with friction),
// the deepest contact's normal pointing from the upper box into the lower one (the lower was
// created first: it is `a`), and the ground carries both weights.
TEST(ContactEvents, StackReportsTheUpperWeightInEveryPairOfRepresentations) {
  for (Representation low : {Representation::Rigid, Representation::Particles})
    for (Representation up : {Representation::Rigid, Representation::Particles}) {
      HybridWorld world;
      const StaticId ground = world.addStaticPlane(Vec3::UnitY(), 0.0f, Material{0.8f, 0.0f});
      BodyDef ld = boxDef(Vec3(0.3f, 0.15f, 0.3f), 3.0f, Vec3(0, 0.155f, 0), low);
      BodyDef ud = boxDef(Vec3::Constant(0.15f), 1.0f, Vec3(0, 0.47f, 0), up);
      ld.material = ud.material = Material{0.8f, 0.0f};
      const BodyId lower = world.createBody(ld);
      const BodyId upper = world.createBody(ud);
      const std::string what = std::string(name(low)) + " under " + name(up);
      int begins = 0, ends = 0, settled = 0;
      double pairImpulse = 0.0, pairScalar = 0.0, groundImpulse = 0.0;
      for (int s = 0; s < 180; ++s) {
        const HybridStepReport& r = world.step();
        for (const ContactEvent& e : eventsOf(r, lower, upper)) {
          begins += e.phase == ContactPhase::Begin;
          ends += e.phase == ContactPhase::End;
          if (s >= 120) {
            EXPECT_EQ(e.a, lower);
            // Down into the lower box; between two particle lattices the deepest pair of
            // spheres may be diagonal neighbours, 45 degrees off the face normal.
            EXPECT_LT(e.normal.y(), up == Representation::Particles && low == up ? -0.65f : -0.99f)
                << what;
            EXPECT_EQ(e.repA, low);
            EXPECT_EQ(e.repB, up);
            pairImpulse -= e.impulse.y();  // a (lower) is pushed down
            pairScalar += e.normalImpulse;
            EXPECT_GT(e.normalImpulse, 0.0f) << what;
            ++settled;
          }
        }
        if (s >= 120)
          for (const ContactEvent& e : eventsOf(r, lower, {}, ground))
            groundImpulse += e.impulse.y();
      }
      EXPECT_EQ(begins, 1) << what;
      EXPECT_EQ(ends, 0) << what;
      ASSERT_EQ(settled, 60) << what;
      EXPECT_NEAR(pairImpulse / 60.0, 1.0 * kG * kDt, 0.01 * kG * kDt) << what;
      EXPECT_NEAR(groundImpulse / 60.0, 4.0 * kG * kDt, 0.01 * 4.0 * kG * kDt) << what;
      EXPECT_GE(pairScalar / 60.0, 0.99 * kG * kDt) << what;
    }
}

// Events are ordered by a's index, bodies before static geometry, and two identical worlds
// report identical event lists.
TEST(ContactEvents, OrderIsByIdsAndDeterministic) {
  auto build = [](HybridWorld& w) {
    w.addStaticPlane(Vec3::UnitY(), 0.0f);
    for (int i = 0; i < 4; ++i)
      w.createBody(boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(0.15f * i, 0.1f + 0.25f * i, 0),
                          i % 2 ? Representation::Particles : Representation::Rigid));
  };
  HybridWorld a, b;
  build(a);
  build(b);
  std::size_t total = 0;
  for (int s = 0; s < 90; ++s) {
    const HybridStepReport& ra = a.step();
    const HybridStepReport& rb = b.step();
    ASSERT_EQ(ra.contacts.size(), rb.contacts.size());
    for (std::size_t k = 0; k < ra.contacts.size(); ++k) {
      const ContactEvent &x = ra.contacts[k], &y = rb.contacts[k];
      EXPECT_EQ(x.a, y.a);
      EXPECT_EQ(x.b, y.b);
      EXPECT_EQ(x.staticId, y.staticId);
      EXPECT_EQ(x.phase, y.phase);
      EXPECT_EQ(x.normalImpulse, y.normalImpulse);
      if (k == 0) continue;
      const ContactEvent& p = ra.contacts[k - 1];
      const auto key = [](const ContactEvent& e) {
        return std::pair(e.a.index, e.b.isSet() ? e.b.index : 0x80000000u | e.staticId.index);
      };
      EXPECT_LT(key(p), key(x));
    }
    total += ra.contacts.size();
  }
  EXPECT_GT(total, 0u);
}

// Off: no events.
TEST(ContactEvents, OffWhenDisabled) {
  HybridSettings s;
  s.contactEvents = false;
  HybridWorld world(s);
  world.addStaticPlane(Vec3::UnitY(), 0.0f);
  world.createBody(boxDef(Vec3::Constant(0.2f), 1.0f, Vec3(0, 0.2f, 0)));
  world.createBody(boxDef(Vec3::Constant(0.2f), 1.0f, Vec3(1, 0.2f, 0), Representation::Particles));
  for (int i = 0; i < 10; ++i) EXPECT_TRUE(world.step().contacts.empty());
}

}  // namespace
}  // namespace chimera::test
