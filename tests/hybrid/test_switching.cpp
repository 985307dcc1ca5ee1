// Switches by request: applied at the next step boundary, with an event carrying the bridge's
// report; a body switched in mid-air stays on its twin's path; a resting body does not pop.
#include "hybrid_fixtures.h"

namespace chimera::test {
namespace {

constexpr float kDt = 1.0f / 60.0f;

// Two identical flying boxes, 10 m apart along x, in the same representation.
struct Twins {
  HybridWorld world;
  BodyId a, b;
  explicit Twins(Representation rep) {
    BodyDef d = boxDef(Vec3(0.3f, 0.2f, 0.15f), 2.0f, Vec3(-5.0f, 20.0f, 0.0f), rep);
    d.pose.orientation = Quat(Eigen::AngleAxisf(0.4f, Vec3(1, 1, 0).normalized()));
    d.linearVelocity = Vec3(1.0f, 5.0f, -0.5f);
    d.angularVelocity = Vec3(0.3f, 2.0f, 0.7f);
    a = world.createBody(d);
    d.pose.position.x() += 10.0f;
    b = world.createBody(d);
  }
};

void expectTwinsAgree(const Twins& t, const char* what) {
  const Vec3 offset(10.0f, 0.0f, 0.0f);
  const float com = (t.world.centerOfMass(t.b) - t.world.centerOfMass(t.a) - offset).norm();
  const Vec3 wa = t.world.angularVelocity(t.a), wb = t.world.angularVelocity(t.b);
  const float spin = (wb - wa).norm() / wa.norm();
  ::testing::Test::RecordProperty(std::string(what) + "_com_error_m", std::to_string(com));
  ::testing::Test::RecordProperty(std::string(what) + "_omega_rel_error", std::to_string(spin));
  std::printf("%s: COM error %.3g m, angular velocity error %.3g relative\n", what, com, spin);
  EXPECT_LE(com, 1e-3f) << what;
  EXPECT_LE(spin, 1e-3f) << what;
}

TEST(Switching, RequestIsAppliedAtTheNextStepWithAnEventAndAReport) {
  HybridWorld w;
  const BodyId id = w.createBody(boxDef(Vec3::Constant(0.3f), 1.0f, Vec3(0, 5, 0)));
  w.requestSwitch(id, Representation::Particles);
  EXPECT_TRUE(w.switchPending(id));
  EXPECT_EQ(w.representation(id), Representation::Rigid);
  const HybridStepReport& r = w.step();
  ASSERT_EQ(r.switches.size(), 1u);
  EXPECT_EQ(r.switches[0].body, id);
  EXPECT_EQ(r.switches[0].to, Representation::Particles);
  EXPECT_EQ(r.switches[0].cause, SwitchCause::Request);
  EXPECT_TRUE(r.switches[0].freeFlight);
  EXPECT_NEAR(r.switches[0].report.kineticEnergyBefore, r.switches[0].report.kineticEnergyAfter,
              1e-4 * r.switches[0].report.kineticEnergyBefore);
  EXPECT_EQ(w.representation(id), Representation::Particles);
  EXPECT_FALSE(w.switchPending(id));
  EXPECT_NEAR(w.mass(id), 1.0f, 1e-5f);
  EXPECT_GT(w.particlePositions(id).size(), 8u);
  // Same id, rigid again.
  w.requestSwitch(id, Representation::Rigid);
  w.step();
  EXPECT_EQ(w.representation(id), Representation::Rigid);
  EXPECT_TRUE(w.particlePositions(id).empty());
  EXPECT_EQ(w.particleWorld().particleCount(), 0u);
}

TEST(Switching, SwitchesApplyInAscendingBodyOrderAndTheLastRequestWins) {
  HybridWorld w;
  std::vector<BodyId> ids;
  for (int i = 0; i < 4; ++i)
    ids.push_back(w.createBody(boxDef(Vec3::Constant(0.3f), 1.0f, Vec3(2.0f * i, 5, 0))));
  w.requestSwitch(ids[3], Representation::Particles);
  w.requestSwitch(ids[1], Representation::Particles);
  w.requestSwitch(ids[2], Representation::Particles);
  w.requestSwitch(ids[2], Representation::Rigid);  // cancels
  const HybridStepReport& r = w.step();
  ASSERT_EQ(r.switches.size(), 2u);
  EXPECT_EQ(r.switches[0].body, ids[1]);
  EXPECT_EQ(r.switches[1].body, ids[3]);
  EXPECT_EQ(w.representation(ids[2]), Representation::Rigid);
}

TEST(Switching, MidAirRigidToParticlesFollowsTheUnswitchedTwin) {
  Twins t(Representation::Rigid);
  simulate(t.world, 15);
  t.world.requestSwitch(t.b, Representation::Particles);
  simulate(t.world, 45);  // 1 s in all
  ASSERT_EQ(t.world.representation(t.b), Representation::Particles);
  // Compare true velocities: the rigid twin's Bullet velocity lags by g dt / 2.
  expectTwinsAgree(t, "rigid_to_particles");
}

TEST(Switching, MidAirParticlesToRigidFollowsTheUnswitchedTwin) {
  Twins t(Representation::Particles);
  simulate(t.world, 15);
  t.world.requestSwitch(t.b, Representation::Rigid);
  simulate(t.world, 45);
  ASSERT_EQ(t.world.representation(t.b), Representation::Rigid);
  expectTwinsAgree(t, "particles_to_rigid");
}

TEST(Switching, FreeFlightVelocityShiftIsHalfAStepOfGravity) {
  HybridWorld w;
  const BodyId id = w.createBody(boxDef(Vec3::Constant(0.3f), 1.0f, Vec3(0, 50, 0)));
  simulate(w, 5);
  const Vec3 before = w.linearVelocity(id);
  w.requestSwitch(id, Representation::Particles);
  w.step();
  // After one particle step from the shifted velocity: v_b + g dt / 2 + g dt.
  const Vec3 expected = before + 1.5f * kDt * w.settings().gravity;
  EXPECT_NEAR((w.linearVelocity(id) - expected).norm(), 0.0f, 1e-4f);
}

TEST(Switching, RestingBodySwitchedBothWaysDoesNotPop) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  const BodyId id = w.createBody(boxDef(Vec3(0.5f, 0.25f, 0.5f), 3.0f, Vec3(0, 0.25f, 0)));
  simulate(w, 60);
  w.requestSwitch(id, Representation::Particles);
  float worst = 0.0f;
  for (int i = 0; i < 60; ++i) {
    const HybridStepReport& r = w.step();
    if (i == 0) {
      ASSERT_EQ(r.switches.size(), 1u);
      EXPECT_FALSE(r.switches[0].freeFlight);
    }
    worst = std::max({worst, maxParticleSpeed(w, id), w.linearVelocity(id).norm()});
  }
  ASSERT_EQ(w.representation(id), Representation::Particles);
  std::printf("resting rigid->particles: largest speed %.3g m/s\n", worst);
  EXPECT_LT(worst, 0.1f);
  w.requestSwitch(id, Representation::Rigid);
  worst = 0.0f;
  for (int i = 0; i < 60; ++i) {
    w.step();
    worst = std::max(worst, w.linearVelocity(id).norm() +
                                w.angularVelocity(id).norm() * 0.75f);  // corner speed bound
  }
  ASSERT_EQ(w.representation(id), Representation::Rigid);
  std::printf("resting particles->rigid: largest speed %.3g m/s\n", worst);
  EXPECT_LT(worst, 0.1f);
  EXPECT_NEAR(w.centerOfMass(id).y(), 0.25f, 0.02f);
}

TEST(Switching, StaticMeshHoldsBothRepresentations) {
  HybridWorld w;
  const std::vector<Vec3> v = {{-5, 0, -5}, {5, 0, -5}, {5, 0, 5}, {-5, 0, 5}};
  const std::vector<std::array<std::uint32_t, 3>> t = {{0, 2, 1}, {0, 3, 2}};
  w.addStaticMesh(v, t);
  const BodyId a = w.createBody(boxDef(Vec3::Constant(0.25f), 1.0f, Vec3(-1, 1, 0)));
  const BodyId b =
      w.createBody(boxDef(Vec3::Constant(0.25f), 1.0f, Vec3(1, 1, 0), Representation::Particles));
  simulate(w, 120);
  EXPECT_NEAR(w.bounds(a).min.y(), 0.0f, 0.03f);
  EXPECT_NEAR(w.bounds(b).min.y(), 0.0f, 0.03f);
}

TEST(Switching, QueriesAgreeAcrossRepresentations) {
  HybridSettings s;
  s.gravity = Vec3::Zero();
  HybridWorld w(s);
  BodyDef d = boxDef(Vec3(0.4f, 0.3f, 0.2f), 2.0f, Vec3(1, 2, 3));
  d.linearVelocity = Vec3(1, 0, 0);
  d.angularVelocity = Vec3(0, 1, 0.5f);
  const BodyId id = w.createBody(d);
  const float ke = w.kineticEnergy(id);
  const Vec3 p = w.linearMomentum(id), l = w.angularMomentum(id);
  w.requestSwitch(id, Representation::Particles);
  w.step();
  EXPECT_NEAR(w.kineticEnergy(id), ke, 1e-4f * ke);
  EXPECT_NEAR((w.linearMomentum(id) - p).norm(), 0.0f, 1e-4f * p.norm());
  EXPECT_NEAR((w.angularMomentum(id) - l).norm(), 0.0f, 1e-3f * l.norm());
  EXPECT_NEAR(w.mass(id), 2.0f, 1e-5f);
  const Aabb box = w.bounds(id);
  EXPECT_TRUE((box.min.array() < w.centerOfMass(id).array()).all());
  // applyImpulse works in both representations alike.
  w.applyImpulse(id, Vec3(0, 2, 0), w.centerOfMass(id));
  EXPECT_NEAR(w.linearMomentum(id).y(), 2.0f, 1e-4f);
}

}  // namespace
}  // namespace chimera::test
