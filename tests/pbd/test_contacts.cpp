// Contacts as physics: friction stopping distance, bounce height, a stack at rest, collisions
// between groups (momentum), static shapes of every type, and overlapping starts that must not
// gain energy.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "pbd_fixtures.h"

namespace chimera::pbd {
namespace {

using test::cube;

constexpr float kDt = 1.0f / 60.0f;

Material material(float mu, float e = 0.0f) {
  return {mu, mu, e};
}

// Potential + kinetic energy of every group, J.
float totalEnergy(const ParticleWorld& w) {
  float e = 0.0f;
  for (GroupHandle g : w.groups())
    e += w.kineticEnergy(g) - w.mass(g) * w.settings().gravity.dot(w.centerOfMass(g));
  return e;
}

// A cluster sliding at v0 on a plane with kinetic friction mu decelerates at mu g and stops
// after v0^2 / (2 mu g). Tolerance 5% (the issue's).
TEST(Friction, SlidingClusterStopsAtTheCoulombDistance) {
  for (float mu : {0.3f, 0.6f}) {
    const float r = 0.05f, v0 = 3.0f;
    ParticleWorld world;
    // Materials multiply (Bullet's rule): a ground of friction 1 leaves the body's mu.
    world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f, material(1.0f)));
    GroupDef def = cube(3, r, Vec3(0, 2 * r + r, 0), 2.0f, 1.0f, Vec3(v0, 0, 0));
    def.material = material(mu);
    const GroupHandle g = world.addGroup(def);
    const float x0 = world.centerOfMass(g).x();
    for (int s = 0; s < 300; ++s) world.step(kDt);
    const float expected = v0 * v0 / (2.0f * mu * 9.81f);
    EXPECT_NEAR((world.centerOfMass(g).x() - x0) / expected, 1.0f, 0.05f) << "mu " << mu;
    EXPECT_LT(world.linearMomentum(g).norm(), 1e-3f);  // and stays stopped
  }
}

TEST(Friction, StaticFrictionHoldsAClusterOnASlope) {
  // 20 degree slope, mu = 0.6 > tan(20 deg) = 0.36: no sliding.
  const float angle = 20.0f * 3.14159265f / 180.0f;
  const Vec3 n(-std::sin(angle), std::cos(angle), 0);
  ParticleWorld world;
  world.addCollider(Collider::plane(n, 0.0f, material(1.0f)));  // combined: 0.6
  GroupDef def = cube(3, 0.05f, Vec3::Zero(), 1.0f);
  const Quat tilt(Eigen::AngleAxisf(angle, Vec3::UnitZ()));  // face down on the slope
  for (ParticleDef& p : def.particles) p.position = n * 0.15f + tilt * p.position;
  def.material = material(0.6f);
  const GroupHandle g = world.addGroup(def);
  for (int s = 0; s < 30; ++s) world.step(kDt);  // settle
  const Vec3 c0 = world.centerOfMass(g);
  for (int s = 0; s < 120; ++s) world.step(kDt);
  EXPECT_LT((world.centerOfMass(g) - c0).norm(), 2e-3f);  // creeps at most 2 mm in 2 s
}

// Dropped from height h onto a plane with restitution e, a rigid cluster rebounds to e^2 h.
// Tolerance 5% (the issue's).
TEST(Restitution, DroppedClusterReboundsToESquaredH) {
  for (float e : {0.5f, 0.8f}) {
    const float r = 0.05f, drop = 1.0f;
    ParticleWorld world;
    // Restitution multiplies (Bullet's rule): a ground of e = 1 leaves the body's e.
    world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f, material(0.5f, 1.0f)));
    GroupDef def = cube(3, r, Vec3(0, 3 * r + drop, 0), 1.0f);
    def.material = material(0.5f, e);
    const GroupHandle g = world.addGroup(def);
    const float rest = 3 * r;  // centre height when resting on the plane
    bool bounced = false;
    float apex = 0.0f;
    for (int s = 0; s < 120; ++s) {
      world.step(kDt);
      const float vy = world.linearMomentum(g).y();
      if (!bounced && vy > 0) bounced = true;
      if (bounced) apex = std::max(apex, world.centerOfMass(g).y() - rest);
      if (bounced && vy < 0) break;
    }
    ASSERT_TRUE(bounced);
    EXPECT_NEAR(apex / (e * e * drop), 1.0f, 0.05f) << "e " << e;
  }
}

TEST(Restitution, RestingClusterStaysQuiet) {
  ParticleWorld world;
  world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f, material(0.5f, 0.9f)));
  GroupDef def = cube(3, 0.05f, Vec3(0, 0.15f, 0), 1.0f);
  def.material = material(0.5f, 0.9f);
  const GroupHandle g = world.addGroup(def);
  for (int s = 0; s < 120; ++s) world.step(kDt);
  // Below the restitution threshold (2 |g| h ~ 3 cm/s) contacts do not bounce: at rest.
  float vmax = 0.0f;
  for (const Vec3& v : world.velocities(g)) vmax = std::max(vmax, v.norm());
  EXPECT_LT(vmax, 0.02f);
  EXPECT_NEAR(world.centerOfMass(g).y(), 0.15f, 2e-3f);
}

// Five rigid clusters stacked on the ground stay standing: drift under 1 cm in 10 s.
TEST(Stack, FiveRigidClustersStayStanding) {
  const float r = 0.05f, side = 6 * r;
  ParticleWorld world;
  world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f, material(0.6f)));
  std::vector<GroupHandle> boxes;
  std::vector<Vec3> start;
  for (int i = 0; i < 5; ++i) {
    GroupDef def = cube(3, r, Vec3(0, 0.5f * side + i * side, 0), 1.0f);
    def.material = material(0.6f);
    boxes.push_back(world.addGroup(def));
    start.push_back(world.centerOfMass(boxes.back()));
  }
  for (int s = 0; s < 600; ++s) world.step(kDt);
  for (int i = 0; i < 5; ++i) {
    EXPECT_LT((world.centerOfMass(boxes[i]) - start[i]).norm(), 0.01f) << "box " << i;
    EXPECT_LT(world.linearMomentum(boxes[i]).norm(), 0.01f) << "box " << i;
  }
}

// Two clusters colliding head on in zero gravity: momentum is exchanged through contacts
// only, so the total is conserved to rounding (1e-5 relative).
TEST(GroupContacts, HeadOnCollisionConservesMomentum) {
  WorldSettings s;
  s.gravity = Vec3::Zero();
  ParticleWorld world(s);
  const GroupHandle a =
      world.addGroup(cube(3, 0.05f, Vec3(-0.5f, 0, 0), 1.0f, 1.0f, Vec3(2, 0, 0)));
  const GroupHandle b =
      world.addGroup(cube(3, 0.05f, Vec3(0.5f, 0.05f, 0), 3.0f, 0.5f, Vec3(-1, 0, 0.3f)));
  const Vec3 p0 = test::totalMomentum(world);
  for (int i = 0; i < 60; ++i) world.step(kDt);
  EXPECT_LT((test::totalMomentum(world) - p0).norm() / p0.norm(), 1e-5f);
  // They did collide: a's velocity turned around (its mass is a third of b's).
  EXPECT_LT(world.linearMomentum(a).x(), 0.0f);
  // And they do not interpenetrate: nearest particles at least 2 r apart (less 1 mm).
  float closest = 1e9f;
  for (const Vec3& pa : world.positions(a))
    for (const Vec3& pb : world.positions(b)) closest = std::min(closest, (pa - pb).norm());
  EXPECT_GT(closest, 0.1f - 1e-3f);
  (void)b;
}

TEST(GroupContacts, ManySmallGroupsFindEachOtherThroughTheSpatialHash) {
  // 400 single-particle groups poured into a box: none may end inside another.
  ParticleWorld world;
  world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f));
  for (const Vec3& n : {Vec3(1, 0, 0), Vec3(-1, 0, 0), Vec3(0, 0, 1), Vec3(0, 0, -1)})
    world.addCollider(Collider::plane(n, -0.3f));
  for (int i = 0; i < 400; ++i) {
    GroupDef def;
    ParticleDef p;
    p.radius = 0.03f;
    p.position = Vec3(-0.25f + 0.05f * (i % 10), 0.1f + 0.07f * (i / 40),
                      -0.25f + 0.05f * ((i / 10) % 4) + 0.003f * (i % 7));
    def.particles.push_back(p);
    world.addGroup(def);
  }
  for (int s = 0; s < 180; ++s) world.step(kDt);
  std::vector<Vec3> all;
  for (GroupHandle g : world.groups()) all.push_back(world.positions(g)[0]);
  float worst = 0.0f;
  for (std::size_t i = 0; i < all.size(); ++i)
    for (std::size_t j = i + 1; j < all.size(); ++j)
      worst = std::max(worst, 0.06f - (all[i] - all[j]).norm());
  EXPECT_LT(worst, 3e-3f);  // overlap below 5% of a diameter
  for (const Vec3& x : all) EXPECT_GT(x.y(), 0.03f - 3e-3f);
}

TEST(GroupContacts, TheSpatialHashFindsExactlyThePairsThatMayTouch) {
  // 700 single-particle groups of radii 2-5 cm scattered in a 0.6 m cube, every third one not
  // colliding with groups (it stays out of the hash). At rest without gravity the candidate
  // margin is contactMargin alone, so the candidates of the first step (particleContacts) are
  // exactly the pairs of colliding groups closer than r_a + r_b + margin: counted here by brute
  // force. A particle wrongly left out of the hash, or a non-colliding one let in, or a pair
  // found twice, changes the count.
  WorldSettings settings;
  settings.gravity = Vec3::Zero();
  ParticleWorld world(settings);
  std::uint32_t seed = 12345u;
  auto uniform = [&seed] {
    seed = seed * 1664525u + 1013904223u;
    return float(seed >> 8) / 16777216.0f;
  };
  std::vector<Vec3> x;
  std::vector<float> r;
  std::vector<bool> collides;
  for (int i = 0; i < 700; ++i) {
    GroupDef def;
    ParticleDef p;
    p.radius = 0.02f + 0.03f * uniform();
    p.position = 0.6f * Vec3(uniform(), uniform(), uniform());
    def.particles.push_back(p);
    def.collideWithGroups = i % 3 != 1;
    world.addGroup(def);
    x.push_back(p.position);
    r.push_back(p.radius);
    collides.push_back(def.collideWithGroups);
  }
  std::uint32_t expected = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    for (std::size_t j = i + 1; j < x.size(); ++j) {
      const float cutoff = r[i] + r[j] + settings.contactMargin;
      if (collides[i] && collides[j] && (x[i] - x[j]).squaredNorm() < cutoff * cutoff) ++expected;
    }
  ASSERT_GT(expected, 500u);  // the scene has plenty of close pairs to miss
  EXPECT_EQ(world.step(kDt).particleContacts, expected);
}

TEST(StaticShapes, ParticlesRestOnEveryShapeType) {
  const float r = 0.05f;
  struct Case {
    Collider c;
    Vec3 top;  // surface point under the particle
  };
  Pose tilted;
  tilted.position = Vec3(0, 0, 0);
  const Case cases[] = {
      {Collider::plane(Vec3::UnitY(), 0.5f), Vec3(0, 0.5f, 0)},
      {Collider::box(Vec3(1, 0.5f, 1), tilted), Vec3(0, 0.5f, 0)},
      {Collider::sphere(0.5f, Vec3::Zero()), Vec3(0, 0.5f, 0)},
      {Collider::capsule(0.5f, 1.0f,
                         Pose{Vec3::Zero(), Quat(Eigen::AngleAxisf(1.5707963f, Vec3::UnitZ()))}),
       Vec3(0, 0.5f, 0)},
  };
  for (const Case& c : cases) {
    ParticleWorld world;
    Collider col = c.c;
    col.material = material(1.0f);
    world.addCollider(col);
    GroupDef def;
    ParticleDef p;
    p.radius = r;
    p.position = c.top + Vec3(0, r + 0.2f, 0);
    def.particles.push_back(p);
    def.material = material(1.0f);
    const GroupHandle g = world.addGroup(def);
    for (int s = 0; s < 120; ++s) world.step(kDt);
    EXPECT_NEAR(world.positions(g)[0].y(), c.top.y() + r, 1e-3f) << int(c.c.type);
    EXPECT_NEAR(world.positions(g)[0].x(), 0.0f, 1e-3f) << int(c.c.type);
  }
}

// Particles created inside a box or overlapping another group must be pushed out without
// gaining energy (pre-stabilisation moves positions, not velocities).
TEST(InitialOverlap, DoesNotInjectEnergy) {
  WorldSettings s;
  s.gravity = Vec3::Zero();
  ParticleWorld world(s);
  world.addCollider(Collider::box(Vec3(0.5f, 0.5f, 0.5f), Pose{}));
  GroupDef inside = cube(2, 0.05f, Vec3(0.45f, 0.2f, 0), 1.0f);  // half inside the box
  const GroupHandle g = world.addGroup(inside);
  // overlaps g by 2 cm (a fifth of a particle diameter)
  const GroupHandle h = world.addGroup(cube(2, 0.05f, Vec3(0.53f, 0.2f, 0.01f), 1.0f));
  for (int i = 0; i < 60; ++i) world.step(kDt);
  EXPECT_LT(world.kineticEnergy(g) + world.kineticEnergy(h), 1e-4f);  // was 0: none gained
  const Vec3 c = world.centerOfMass(g);
  EXPECT_GT(std::max({c.x() - 0.5f, c.y() - 0.5f, std::fabs(c.z()) - 0.5f}), 0.0f);  // out
}

// Grains (groups without constraints) created overlapping: pre-stabilisation leaves pairs of
// two grains to the sub-steps, whose contacts resolve an overlap present at a sub-step's start
// without velocity (src/README.md, "Contacts and friction"). 27 grains of radius 5 cm on a
// lattice of 7 cm (each overlapping its neighbours by 3 cm), zero gravity, e = 1.
TEST(InitialOverlap, GrainsSeparateWithoutGainingEnergy) {
  WorldSettings s;
  s.gravity = Vec3::Zero();
  ParticleWorld world(s);
  const float r = 0.05f, spacing = 0.07f;
  std::vector<GroupHandle> grains;
  GroupDef def;
  def.material = material(0.5f, 1.0f);
  def.particles.resize(1);
  def.particles[0].radius = r;
  for (int i = 0; i < 27; ++i) {
    def.particles[0].position = spacing * Vec3(float(i % 3), float(i / 9), float((i / 3) % 3));
    grains.push_back(world.addGroup(def));
  }
  float largest = 0.0f;
  for (int step = 0; step < 60; ++step) {
    world.step(kDt);
    float e = 0.0f;
    for (GroupHandle g : grains) e += world.kineticEnergy(g);
    largest = std::max(largest, e);
  }
  // A correction counted as velocity would give 3 cm per sub-step, 18 m/s (~4 kJ in all); the
  // rounding of a 3 cm move in single precision gives ~1e-9 m, 1e-6 m/s: ~1e-11 J for 27 kg.
  EXPECT_LT(largest, 1e-6f);
  float closest = 1.0f;
  for (std::size_t a = 0; a < grains.size(); ++a)
    for (std::size_t b = a + 1; b < grains.size(); ++b)
      closest =
          std::min(closest, (world.centerOfMass(grains[a]) - world.centerOfMass(grains[b])).norm());
  // Apart: 0.1 mm is pre-stabilisation's own tolerance (WorldSettings).
  EXPECT_GT(closest, 2.0f * r - 1e-4f);
}

TEST(Energy, FallingClusterDoesNotGainEnergyOnImpact) {
  ParticleWorld world;
  world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f, material(0.5f, 0.3f)));
  GroupDef def = cube(3, 0.05f, Vec3(0, 1, 0), 1.0f, 1.0f, Vec3(0.5f, 0, 0), Vec3(1, 2, 0.5f));
  def.material = material(0.5f, 0.3f);
  world.addGroup(def);
  const float e0 = totalEnergy(world);
  float emax = e0;
  for (int s = 0; s < 240; ++s) {
    world.step(kDt);
    emax = std::max(emax, totalEnergy(world));
  }
  EXPECT_LT(emax, e0 * 1.001f);  // never above the start (0.1%: rounding of potential energy)
  EXPECT_LT(totalEnergy(world), 0.5f * e0);
}

}  // namespace
}  // namespace chimera::pbd

namespace chimera::pbd::test {
namespace {

// Tunnelling: a particle of radius 2 cm at 100 m/s (17 cm per sub-step at 60 Hz / 10 sub-steps,
// 4x its radius) at a static plate 1 cm thick, zero gravity. With the speed clamp off
// (maxSubstepTravel 0) it passes through in one sub-step and ends behind the plate; with the
// clamp at one radius per sub-step (12 m/s) it reaches the plate at that speed and stays in
// front: its centre never gets past the plate's face minus its radius by more than 2 mm (the
// contact's projection resolves it within the sub-step; 10 % of the radius). The clamp only
// slows: the speed never exceeds r / h. The same for a rigid cluster (a 27-particle cube).
struct Shot {
  float finalZ = 0, deepest = -1, fastest = 0;
};
Shot shoot(float travel, bool cluster) {
  WorldSettings s;
  s.gravity = Vec3::Zero();
  s.maxSubstepTravel = travel;
  ParticleWorld world(s);
  Pose plate;
  plate.position = Vec3(0, 0, 1.0f);
  world.addCollider(Collider::box(Vec3(0.5f, 0.5f, 0.005f), plate));
  GroupDef def;
  if (cluster) {
    def = cube(3, 0.02f, Vec3(0, 0, 0), 0.1f, 1.0f, Vec3(0, 0, 100.0f));
  } else {
    ParticleDef p;
    p.radius = 0.02f;
    p.mass = 0.01f;
    p.velocity = Vec3(0, 0, 100.0f);
    def.particles.push_back(p);
  }
  const GroupHandle g = world.addGroup(def);
  Shot r;
  for (int i = 0; i < 30; ++i) {
    world.step(1.0f / 60.0f);
    float front = -1e9f;
    for (const Vec3& x : world.positions(g)) front = std::max(front, x.z());
    r.deepest = std::max(r.deepest, front - (0.995f - 0.02f));
    for (const Vec3& v : world.velocities(g)) r.fastest = std::max(r.fastest, v.norm());
  }
  r.finalZ = world.centerOfMass(g).z();
  return r;
}

// With default settings nothing slows a fast body that hits nothing: a 27-particle cube of 2 cm
// particles at 16 m/s (the showcase's ball speed; one radius per sub-step would clamp it to
// 12 m/s) keeps its momentum in free flight to rounding (1e-5 relative, float sums over 27
// particles and 10 steps).
TEST(Tunnelling, DefaultSettingsKeepAFastBodysMomentum) {
  WorldSettings s;
  s.gravity = Vec3::Zero();
  ParticleWorld world(s);
  const GroupHandle g =
      world.addGroup(cube(3, 0.02f, Vec3(0, 0, 0), 0.1f, 1.0f, Vec3(0, 0, 16.0f)));
  const Vec3 p0 = world.linearMomentum(g);
  for (int i = 0; i < 10; ++i) world.step(1.0f / 60.0f);
  EXPECT_LT((world.linearMomentum(g) - p0).norm(), 1e-5f * p0.norm());
}

TEST(Tunnelling, FastParticleDoesNotPassThroughAThinStaticBox) {
  EXPECT_GT(shoot(0.0f, false).finalZ, 1.005f) << "without the clamp the particle tunnels";
  const Shot clamped = shoot(1.0f, false);
  EXPECT_LT(clamped.finalZ, 0.995f);
  EXPECT_LT(clamped.deepest, 0.002f);
  EXPECT_LE(clamped.fastest, 0.02f * 600.0f * (1.0f + 1e-5f));
}

TEST(Tunnelling, FastRigidClusterDoesNotPassThroughAThinStaticBox) {
  EXPECT_GT(shoot(0.0f, true).finalZ, 1.005f) << "without the clamp the cube tunnels";
  const Shot clamped = shoot(1.0f, true);
  EXPECT_LT(clamped.finalZ, 0.995f);
  EXPECT_LT(clamped.deepest, 0.002f);
}

}  // namespace
}  // namespace chimera::pbd::test
