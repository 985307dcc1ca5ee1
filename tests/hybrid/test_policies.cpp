// Policies: impact turns a body into particles, rest turns it back, a projectile fractures a
// breakable body, regions of interest and the particle budget decide representations.
#include "hybrid_fixtures.h"

namespace chimera::test {
namespace {

TEST(Policies, DroppedBoxTurnsIntoParticlesOnImpactThenRigidAtRest) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  BodyDef d = boxDef(Vec3::Constant(0.25f), 2.0f, Vec3(0, 3.0f, 0));
  d.policies.impact = {true, 1.0f};
  d.policies.rest.enabled = true;
  const BodyId id = w.createBody(d);
  int impactStep = -1, restStep = -1;
  for (int i = 0; i < 400 && restStep < 0; ++i) {
    for (const SwitchEvent& e : w.step().switches) {
      ASSERT_EQ(e.body, id);
      if (e.cause == SwitchCause::Impact && impactStep < 0) impactStep = i;
      if (e.cause == SwitchCause::Rest && impactStep >= 0) restStep = i;
    }
  }
  std::printf("impact at step %d, rest at step %d\n", impactStep, restStep);
  ASSERT_GE(impactStep, 0);
  ASSERT_GT(restStep, impactStep);
  EXPECT_EQ(w.representation(id), Representation::Rigid);
  simulate(w, 30);
  // Rigid and at rest on the ground, and the impact policy did not fire again.
  EXPECT_EQ(w.representation(id), Representation::Rigid);
  EXPECT_NEAR(w.centerOfMass(id).y(), 0.25f, 0.02f);
  EXPECT_LT(w.linearVelocity(id).norm(), 0.05f);
}

TEST(Policies, FastProjectileFracturesABreakableBodyFragmentMomentaAddUp) {
  HybridSettings s;
  s.gravity = Vec3::Zero();
  HybridWorld w(s);
  const BodyId target = w.createBody(breakableSlab(4.0f, Vec3::Zero()));
  BodyDef p = boxDef(Vec3::Constant(0.1f), 2.0f, Vec3(0.05f, 0.05f, -1.0f));
  p.shape = bridge::ShapeDesc::sphere(0.1f);
  p.linearVelocity = Vec3(0, 0, 20.0f);
  const BodyId projectile = w.createBody(p);
  const Eigen::Vector3d p0 = totalMomentum(w);
  const FractureEvent* found = nullptr;
  std::vector<FractureEvent> events;
  for (int i = 0; i < 120 && events.empty(); ++i)
    for (const FractureEvent& e : w.step().fractures) events.push_back(e);
  ASSERT_FALSE(events.empty()) << "the body never fractured";
  found = &events.front();
  EXPECT_EQ(found->parent, target);
  EXPECT_FALSE(w.contains(target));
  EXPECT_GE(found->fragments.size(), 2u);
  const double dp = (found->linearMomentumAfter - found->linearMomentumBefore).norm() /
                    found->linearMomentumBefore.norm();
  const double dl = (found->angularMomentumAfter - found->angularMomentumBefore).norm() /
                    std::max(found->angularMomentumBefore.norm(), 1e-3);
  std::printf("fracture: %zu fragments, linear momentum error %.3g, angular %.3g\n",
              found->fragments.size(), dp, dl);
  EXPECT_LE(dp, 1e-4);
  EXPECT_LE(dl, 1e-3);
  // The fragments are rigid bodies whose momenta, with the projectile's, give the total.
  Eigen::Vector3d sum = w.linearMomentum(projectile).cast<double>();
  for (BodyId f : found->fragments) {
    EXPECT_EQ(w.representation(f), Representation::Rigid);
    sum += w.linearMomentum(f).cast<double>();
  }
  EXPECT_LE((sum - p0).norm() / p0.norm(), 1e-4);
}

TEST(Policies, RegionOfInterestMakesParticlesInsideAndRigidOutside) {
  HybridSettings s;
  s.gravity = Vec3::Zero();
  HybridWorld w(s);
  BodyDef d = boxDef(Vec3::Constant(0.2f), 1.0f, Vec3(-3, 0, 0));
  d.policies.regionOfInterest = true;
  d.linearVelocity = Vec3(3, 0, 0);
  const BodyId id = w.createBody(d);
  const Aabb region{Vec3(-1, -1, -1), Vec3(1, 1, 1)};
  w.setRegionsOfInterest(std::span(&region, 1));
  bool wasParticles = false;
  for (int i = 0; i < 120; ++i) {
    w.step();
    const float x = w.centerOfMass(id).x();
    if (x > -0.8f && x < 0.8f) {
      EXPECT_EQ(w.representation(id), Representation::Particles) << "x = " << x;
      wasParticles = true;
    }
    if (x > 1.3f || x < -1.3f) {
      EXPECT_EQ(w.representation(id), Representation::Rigid);
    }
  }
  EXPECT_TRUE(wasParticles);
}

TEST(Policies, ParticleBudgetTurnsTheLeastEnergeticClustersRigid) {
  HybridSettings s;
  s.gravity = Vec3::Zero();
  HybridWorld w(s);
  std::vector<BodyId> ids;
  for (int i = 0; i < 4; ++i) {
    BodyDef d = boxDef(Vec3::Constant(0.2f), 1.0f, Vec3(2.0f * i, 0, 0), Representation::Particles);
    d.linearVelocity = Vec3(0, 0.1f * float(i + 1), 0);  // body 0 has the least energy
    ids.push_back(w.createBody(d));
  }
  const std::uint32_t perBody = std::uint32_t(w.clusterTemplate(ids[0])->size());
  w.step();
  ASSERT_EQ(w.particleWorld().particleCount(), 4 * perBody);
  HybridSettings capped = s;
  capped.particleBudget = 2 * perBody;
  HybridWorld v(capped);
  std::vector<BodyId> vs;
  for (int i = 0; i < 4; ++i) {
    BodyDef d = boxDef(Vec3::Constant(0.2f), 1.0f, Vec3(2.0f * i, 0, 0), Representation::Particles);
    d.linearVelocity = Vec3(0, 0.1f * float(i + 1), 0);
    d.policies.budget = true;
    vs.push_back(v.createBody(d));
  }
  v.step();  // over budget: the two slowest are queued
  v.step();
  EXPECT_EQ(v.representation(vs[0]), Representation::Rigid);
  EXPECT_EQ(v.representation(vs[1]), Representation::Rigid);
  EXPECT_EQ(v.representation(vs[2]), Representation::Particles);
  EXPECT_EQ(v.representation(vs[3]), Representation::Particles);
  EXPECT_LE(v.particleWorld().particleCount(), capped.particleBudget);
  // A switch to particles that would exceed the budget is refused.
  v.requestSwitch(vs[0], Representation::Particles);
  v.step();
  EXPECT_EQ(v.representation(vs[0]), Representation::Rigid);
}

}  // namespace
}  // namespace chimera::test
