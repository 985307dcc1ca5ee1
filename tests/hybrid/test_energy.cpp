// Energy across representations: the ledger balances and attributes, the same material bounces
// and slides alike rigid and as particles, bodies created touching or switched at rest stay
// still, and impacts across the coupling make no energy.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include <deque>

#include "hybrid_fixtures.h"

namespace chimera {
namespace {

using test::boxDef;
using test::simulate;

constexpr float kDt = 1.0f / 60.0f;

// Kinetic + potential energy of every body (what the ledger sums, without elastic links), J.
double worldEnergy(const HybridWorld& w) {
  double e = 0.0;
  for (BodyId id : w.bodies())
    e += w.kineticEnergy(id) - double(w.mass(id)) * w.settings().gravity.dot(w.centerOfMass(id));
  return e;
}

// Largest rise of the world's energy over any window of at most `window` steps, J.
struct RiseTracker {
  explicit RiseTracker(int steps) : window(steps) {}
  void add(double e) {
    for (double prev : recent) worst = std::max(worst, e - prev);
    recent.push_back(e);
    if (int(recent.size()) > window) recent.pop_front();
  }
  int window;
  std::deque<double> recent;
  double worst = 0.0;
};

// ---- the ledger ----

// Its stages add up to the step's change, and the start equals the previous step's end plus
// what the user did between the steps.
TEST(EnergyLedger, StagesAddUpAndUserWorkIsExternal) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  BodyDef box = boxDef(Vec3(0.2f, 0.2f, 0.2f), 2.0f, Vec3(0, 1.5f, 0));
  box.policies.impact.enabled = true;
  box.policies.impact.threshold = 1.0f;
  const BodyId a = w.createBody(box);
  w.createBody(boxDef(Vec3(0.2f, 0.2f, 0.2f), 1.0f, Vec3(1, 0.8f, 0), Representation::Particles));
  for (int s = 0; s < 120; ++s) {
    if (s == 60) w.applyImpulse(a, Vec3(3, 0, 0), w.centerOfMass(a));
    const EnergyLedger& e = w.step().energy;
    const double sum = e.external + e.commands + e.rigidStep + e.particleStep + e.writeBack;
    // Doubles summed over a few hundred particles: 1e-9 J.
    EXPECT_NEAR(e.end - e.start, sum - e.external, 1e-9) << "step " << s;
    // The ledger's total is the world's energy as the queries give it (float queries: 1e-4).
    EXPECT_NEAR(e.end, worldEnergy(w), 1e-4 * std::max(1.0, std::fabs(e.end))) << "step " << s;
    if (s == 60) {
      EXPECT_GT(e.external, 1.0) << "the impulse's work is external";
    } else if (s > 0) {
      EXPECT_NEAR(e.external, 0.0, 1e-9) << "step " << s;
    }
  }
}

// A rigid body in free fall: Bullet's semi-implicit Euler loses exactly m g^2 dt^2 / 2 per
// step, and the ledger books it to the rigid step (1 % tolerance: float velocities).
TEST(EnergyLedger, FreeFallLossIsBookedToTheRigidStep) {
  HybridWorld w;
  const float m = 2.0f;
  w.createBody(boxDef(Vec3(0.2f, 0.2f, 0.2f), m, Vec3(0, 0, 0)));
  const double g = 9.81;
  for (int s = 0; s < 20; ++s) {
    const EnergyLedger& e = w.step().energy;
    EXPECT_NEAR(e.rigidStep / (-0.5 * m * g * g * kDt * kDt), 1.0, 0.01) << "step " << s;
    EXPECT_EQ(e.particleStep, 0.0);
  }
}

// ---- the same material behaves the same (Bullet's combination rules on both sides) ----

// Apex of the first rebound above the resting height of a 0.4 m box whose bottom is dropped
// from `drop` m onto a ground of restitution 1 and friction 1 (the products are the body's own
// values).
float reboundApex(Representation rep, float e, float drop = 1.0f) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f, Material{1.0f, 1.0f});
  BodyDef d = boxDef(Vec3(0.2f, 0.2f, 0.2f), 2.0f, Vec3(0, 0.2f + drop, 0), rep);
  d.material = Material{0.5f, e};
  const BodyId id = w.createBody(d);
  bool bounced = false;
  float apex = 0.0f;
  for (int s = 0; s < 180; ++s) {
    w.step();
    const float vy = w.linearVelocity(id).y();
    if (!bounced && vy > 0.05f) bounced = true;
    if (bounced) apex = std::max(apex, w.centerOfMass(id).y() - 0.2f);
    if (bounced && vy < -0.05f) break;
  }
  return apex;
}

// As particles the box rebounds to e^2 h: measured 0.987, 0.991, 0.992 of it for e = 0.3, 0.6,
// 0.9 from 1 m. Tolerance 3 %: the impact sub-step's phase (the box arrives anywhere in it, so
// the rebound starts up to e v h later than it would have, h = dt / 10: 1.2 % of e^2 h at
// e = 0.3) and the position-level share of the impact. With e = 0 neither representation
// bounces (below 1 cm, 1 % of the drop).
TEST(SameMaterial, ParticlesReboundToESquaredH) {
  for (float e : {0.0f, 0.3f, 0.6f, 0.9f}) {
    const float rigid = reboundApex(Representation::Rigid, e);
    const float particles = reboundApex(Representation::Particles, e);
    if (e == 0.0f) {
      EXPECT_LT(rigid, 0.01f);
      EXPECT_LT(particles, 0.01f);
    } else {
      EXPECT_NEAR(particles / (e * e * 1.0f), 1.0f, 0.03f) << "e " << e;
    }
  }
}

// The same height within 5 % rigid and as particles (the bound), for a drop of 1 m.
// Measured (rigid / particles of e^2 h, e = 0.3, 0.6, 0.9): 0.943 / 0.987, 0.974 / 0.991,
// 0.981 / 0.992. A rigid body's impact with a static plane it bounces on is met at its time of
// impact within the step (hybrid/README.md, "Continuous collision detection"); Bullet's own
// discrete contact gave 0.82 at e = 0.3, 18 % short: it finds the box 3 cm deep a step late,
// or asks for e v - d / dt at a gap d. e = 0 is covered by ParticlesReboundToESquaredH.
void expectSameRebound(float e, float tolerance) {
  const float rigid = reboundApex(Representation::Rigid, e);
  const float particles = reboundApex(Representation::Particles, e);
  std::printf("[ rebound ] e %.1f  e^2 h %.3f  rigid %.4f  particles %.4f\n", e, e * e, rigid,
              particles);
  EXPECT_NEAR(particles / rigid, 1.0f, tolerance) << "e " << e << " rigid " << rigid;
}

TEST(SameMaterial, ReboundsToTheSameHeightRigidAndAsParticles) {
  for (float e : {0.3f, 0.6f, 0.9f}) expectSameRebound(e, 0.05f);
}

// Where in its 1/60 s step a rigid box arrives decides its rebound: Bullet's semi-implicit Euler
// flight reaches y0 + u^2 / 2g - u dt / 2 from a launch at y0 with u, and the step's remainder
// after the impact adds between 0 and u dt; the fall before it is short of its height by up to
// v dt / 2 in the same way, e^2 of that in the rebound. So a single rigid rebound lies within
// (u + e u) dt / 2 of e^2 h (+-16 % at e = 0.3 from 1 m; the particles' sub-steps and exact
// free flight make it +-1.2 %). Over eight drops spread across one step of travel (the arrival
// phase a user does not control) the mean rebounds agree within 5 % (measured rigid / particles
// 0.967 / 0.967, 0.986 / 0.989, 0.991 / 0.993 of e^2 h at e = 0.3, 0.6, 0.9), every single rigid
// rebound lies within the phase bound above (plus 1 cm: the apex sampled at step ends), every
// particle one within 7 % of e^2 h (measured 0.953-0.993).
TEST(SameMaterial, ReboundsAgreeOverTheArrivalPhase) {
  const float g = 9.81f, dt = 1.0f / 60.0f;
  for (float e : {0.3f, 0.6f, 0.9f}) {
    double rigidSum = 0.0, particleSum = 0.0;
    for (int k = 0; k < 8; ++k) {
      const float drop = 1.0f + std::sqrt(2.0f * g) * dt * float(k) / 8.0f;
      const float u = e * std::sqrt(2.0f * g * drop);
      const float rigid = reboundApex(Representation::Rigid, e, drop);
      const float particles = reboundApex(Representation::Particles, e, drop);
      EXPECT_NEAR(rigid, e * e * drop, 0.5f * (u + e * u) * dt + 0.01f)
          << "e " << e << " drop " << drop;
      EXPECT_NEAR(particles / (e * e * drop), 1.0f, 0.07f) << "e " << e << " drop " << drop;
      rigidSum += rigid / (e * e * drop);
      particleSum += particles / (e * e * drop);
    }
    std::printf("[ rebound ] e %.1f  mean over the phase: rigid %.4f  particles %.4f of e^2 h\n",
                e, rigidSum / 8.0, particleSum / 8.0);
    EXPECT_NEAR(particleSum / rigidSum, 1.0, 0.05) << "e " << e;
  }
}

// Distance a box launched at 3 m/s slides on a ground of friction 1 before it stops.
float slideDistance(Representation rep, float mu) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f, Material{1.0f, 0.0f});
  BodyDef d = boxDef(Vec3(0.2f, 0.2f, 0.2f), 2.0f, Vec3(0, 0.2f, 0), rep);
  d.material = Material{mu, 0.0f};
  d.linearVelocity = Vec3(3.0f, 0, 0);
  const BodyId id = w.createBody(d);
  simulate(w, 240);
  return w.centerOfMass(id).x();
}

TEST(SameMaterial, SlidesTheSameDistanceRigidAndAsParticles) {
  for (float mu : {0.2f, 0.5f}) {
    const float rigid = slideDistance(Representation::Rigid, mu);
    const float particles = slideDistance(Representation::Particles, mu);
    const float coulomb = 9.0f / (2.0f * mu * 9.81f);
    EXPECT_NEAR(rigid / coulomb, 1.0f, 0.05f) << "mu " << mu;
    EXPECT_NEAR(particles / rigid, 1.0f, 0.05f) << "mu " << mu << " rigid " << rigid;
  }
}

// ---- touching starts are still ----

// Potential energy above the ground, J.
double potential(const HybridWorld& w) {
  double e = 0.0;
  for (BodyId id : w.bodies())
    e -= double(w.mass(id)) * w.settings().gravity.dot(w.centerOfMass(id));
  return e;
}

// Bodies created as particles, touching each other and the ground: over 1 s the energy never
// rises by more than 0.1 % of the potential energy, and afterwards no body is faster than
// 1 cm/s (the bounds).
void expectStill(HybridWorld& w, const char* what) {
  const double pe = potential(w);
  const double e0 = worldEnergy(w);
  double worst = 0.0;
  for (int s = 0; s < 60; ++s) {
    w.step();
    worst = std::max(worst, worldEnergy(w) - e0);
  }
  EXPECT_LE(worst, 1e-3 * pe) << what;
  float fastest = 0.0f;
  for (BodyId id : w.bodies()) fastest = std::max(fastest, test::maxParticleSpeed(w, id));
  EXPECT_LT(fastest, 0.01f) << what;
}

// A running-bond wall of 14 bricks (0.4 x 0.2 x 0.2 m; rows of 4, and of 3 offset by half a
// brick, so every brick rests on two below it) created as particles. The bricks are sampled
// with particles inside their surface and the moments matched (the sampler lowers the radius
// from 5 cm to 3.6 cm for the brick's 0.2 m thickness; at 5 cm the inertia map pushed the
// spheres 7.7 mm out and the wall gained 4.7 J in its first second). A first version of this
// test ended the offset rows with a brick whose centre of mass lay on the edge of the brick
// below, which topples in any representation.
TEST(TouchingStarts, WallOfBricksCreatedAsParticlesStaysStill) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  const Vec3 half(0.2f, 0.1f, 0.1f);
  for (int row = 0; row < 4; ++row)
    for (int col = 0; col < 4 - row % 2; ++col)
      w.createBody(boxDef(half, 1.0f, Vec3(0.4f * col + 0.2f * (row % 2), 0.1f + 0.2f * row, 0),
                          Representation::Particles));
  expectStill(w, "wall");
}

TEST(TouchingStarts, ColumnOfBoxesCreatedAsParticlesStaysStill) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  for (int k = 0; k < 6; ++k)
    w.createBody(boxDef(Vec3(0.15f, 0.15f, 0.15f), 1.0f, Vec3(0, 0.15f + 0.3f * k, 0),
                        Representation::Particles));
  expectStill(w, "column");
}

TEST(TouchingStarts, PyramidOfBoxesCreatedAsParticlesStaysStill) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  for (int row = 0; row < 4; ++row)
    for (int k = 0; k < 4 - row; ++k)
      w.createBody(boxDef(Vec3(0.15f, 0.15f, 0.15f), 1.0f,
                          Vec3(0.3f * k + 0.15f * row, 0.15f + 0.3f * row, 0),
                          Representation::Particles));
  expectStill(w, "pyramid");
}

// ---- switching at rest does not pop ----

// A 10 x 10 pile of boxes (a grid of 5 x 5 columns of 4) that Bullet has settled, switched to
// particles (one body in the middle, then all) and back: no body faster than 0.1 m/s in the
// second after each switch, and the energy never more than 1 J above its value at the switch.
class SettledPile : public testing::Test {
 protected:
  void SetUp() override {
    w.addStaticPlane(Vec3::UnitY(), 0.0f);
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 5; ++j)
        for (int k = 0; k < 4; ++k)
          ids.push_back(w.createBody(boxDef(Vec3(0.15f, 0.15f, 0.15f), 1.0f,
                                            Vec3(0.32f * i, 0.16f + 0.31f * k, 0.32f * j))));
    simulate(w, 180);
  }
  void switchAndWatch(const std::vector<BodyId>& which, Representation to, const char* what) {
    for (BodyId id : which) w.requestSwitch(id, to);
    const double e0 = worldEnergy(w);
    double worst = 0.0;
    float fastest = 0.0f;
    for (int s = 0; s < 60; ++s) {
      w.step();
      worst = std::max(worst, worldEnergy(w) - e0);
      for (BodyId id : ids)
        fastest = std::max({fastest, w.linearVelocity(id).norm(), test::maxParticleSpeed(w, id)});
    }
    std::printf("[ pile ] %s: fastest %.4f m/s, energy rise %.4f J\n", what, fastest, worst);
    EXPECT_LT(fastest, 0.1f) << what;
    EXPECT_LT(worst, 1.0) << what;
  }
  HybridWorld w;
  std::vector<BodyId> ids;
};

// One body in the middle of a column of the pile (rigid boxes below and above it) switched to
// particles: the boxes above ride on its particles (their proxies take the end pose, the stack
// on them is carried; hybrid/README.md, Coupling). Before, they sank into the cluster by
// g dt^2 a step and were pushed out at 2.5 m/s (+4.3 J).
TEST_F(SettledPile, OneBodyInTheMiddleSwitchesToParticlesWithoutAPop) {
  const BodyId middle = ids[(2 * 5 + 2) * 4 + 1];
  switchAndWatch({middle}, Representation::Particles, "to particles");
}

// And back to rigid. The box on top of the column used to fall 2 mm when the cluster under its
// neighbour became rigid again (0.13 m/s): while the column rode on the particles it drifted
// away from the box below it at 2-3 mm/s, a gap the stack's lift carried along (carryStack now
// removes such a slow drift). Measured since: 0.097 m/s at the switch back (the bound is
// 0.1 m/s), the energy does not rise.
TEST_F(SettledPile, OneBodyInTheMiddleSwitchesBackToRigidWithoutAPop) {
  const BodyId middle = ids[(2 * 5 + 2) * 4 + 1];
  switchAndWatch({middle}, Representation::Particles, "to particles");
  switchAndWatch({middle}, Representation::Rigid, "back to rigid");
}

TEST_F(SettledPile, TheWholePileSwitchesBothWaysWithoutAPop) {
  switchAndWatch(ids, Representation::Particles, "to particles");
  switchAndWatch(ids, Representation::Rigid, "back to rigid");
}

// ---- impacts across the coupling ----

// Over any 5 consecutive steps the total energy never rises by more than 1 % of the scene's
// energy (the bound; scale: the initial kinetic energy plus the potential energy above
// the ground).
void expectNoRise(HybridWorld& w, int steps, const char* what, int switchAt = -1,
                  BodyId switching = {}) {
  const double scale = worldEnergy(w);
  RiseTracker rise(5);
  rise.add(worldEnergy(w));
  for (int s = 0; s < steps; ++s) {
    if (s == switchAt) w.requestSwitch(switching, Representation::Particles);
    w.step();
    rise.add(worldEnergy(w));
  }
  EXPECT_LE(rise.worst, 0.01 * scale) << what << ": scale " << scale << " J";
}

TEST(CoupledImpacts, RigidBodyHittingParticleBodiesMakesNoEnergy) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  for (int k = 0; k < 3; ++k)
    w.createBody(boxDef(Vec3(0.15f, 0.15f, 0.15f), 1.0f, Vec3(0, 0.15f + 0.3f * k, 0),
                        Representation::Particles));
  BodyDef ball = boxDef(Vec3(0.1f, 0.1f, 0.1f), 3.0f, Vec3(-1.5f, 0.45f, 0));
  ball.shape = bridge::ShapeDesc::sphere(0.12f);
  ball.linearVelocity = Vec3(8.0f, 0, 0);
  w.createBody(ball);
  expectNoRise(w, 120, "rigid ball into particle column");
}

TEST(CoupledImpacts, ParticleBodyHittingRigidBodiesMakesNoEnergy) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  for (int k = 0; k < 3; ++k)
    w.createBody(boxDef(Vec3(0.15f, 0.15f, 0.15f), 1.0f, Vec3(0, 0.15f + 0.3f * k, 0)));
  BodyDef ball =
      boxDef(Vec3(0.15f, 0.15f, 0.15f), 3.0f, Vec3(-1.5f, 0.45f, 0), Representation::Particles);
  ball.linearVelocity = Vec3(8.0f, 0, 0);
  w.createBody(ball);
  expectNoRise(w, 120, "particle box into rigid column");
}

TEST(CoupledImpacts, BodiesSwitchingInTheMiddleOfAnImpactMakeNoEnergy) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  std::vector<BodyId> column;
  for (int k = 0; k < 3; ++k)
    column.push_back(
        w.createBody(boxDef(Vec3(0.15f, 0.15f, 0.15f), 1.0f, Vec3(0, 0.15f + 0.3f * k, 0))));
  BodyDef ball = boxDef(Vec3(0.15f, 0.15f, 0.15f), 3.0f, Vec3(-1.0f, 0.45f, 0));
  ball.linearVelocity = Vec3(8.0f, 0, 0);
  w.createBody(ball);
  // The ball reaches the column after ~5 steps: the middle box switches as it is hit.
  expectNoRise(w, 120, "switch mid-impact", 6, column[1]);
}

}  // namespace
}  // namespace chimera
