// The bugs the API fuzzing found, each reduced to the physics that broke (tests/fuzz/README.md,
// "Bugs found"). Both were impulses beside a body with little inertia that spun it far beyond
// limits::kMaxAngularSpeed, which createBody enforces and applyImpulse did not.
#include <chimera/hybrid/hybrid.h>

#include <gtest/gtest.h>

#include <cstdint>

namespace chimera {
namespace {

constexpr float kDt = 1.0f / 60.0f;

HybridWorld freeSpace() {
  HybridSettings s;
  s.fixedDt = kDt;
  s.gravity = Vec3::Zero();
  return HybridWorld(s);
}

// Seed 4000036: a 0.38 kg sphere of radius 0.12 m as particles took an impulse of ~3 N s a few
// metres from its centre (a valid call: the point is any world point): over I = 2/5 m r^2 =
// 2.2e-3 kg m^2 that spun it at 12,000 rad/s, hundreds of radians per step. The cluster could
// not follow, flew off, impulses at its growing distance spun it faster still, and its kinetic
// energy overflowed. Such an impulse is now refused (limits::kMaxAngularSpeed, as createBody
// refuses such a velocity), in both representations, and changes nothing; one within the
// limit gives exactly the rigid-body response.
TEST(FoundBugs, ImpulseThatWouldSpinABodyBeyondTheLimitIsRefusedInBothRepresentations) {
  for (Representation rep : {Representation::Rigid, Representation::Particles}) {
    HybridWorld w = freeSpace();
    BodyDef d;
    d.shape = bridge::ShapeDesc::sphere(0.12f);
    d.mass = 0.381f;
    d.cluster.particleRadius = 0.04f;
    d.representation = rep;
    d.policies.budget = false;
    const BodyId id = w.createBody(d);
    const std::uint64_t before = w.stateHash();
    // 4 N s, 3 m off: 12 N m s, 5,500 rad/s.
    EXPECT_THROW(w.applyImpulse(id, Vec3(0, 0, 4), Vec3(3, 0, 0)), Error);
    EXPECT_EQ(w.stateHash(), before);
    // 0.5 N s, 1 m off: 0.5 N m s about -y, 0.5 / 2.19e-3 = 228 rad/s. Tolerance: the
    // template reproduces the inertia to float rounding and I^-1 L of the particle sums
    // rounds at 1e-6 relative; 1e-4 leaves room for both.
    const float inertia = 0.4f * 0.381f * 0.12f * 0.12f;
    w.applyImpulse(id, Vec3(0, 0, 0.5f), Vec3(1, 0, 0));
    const Vec3 expected = -Vec3::UnitY() * (0.5f / inertia);
    EXPECT_LT((w.angularVelocity(id) - expected).norm(), 1e-4f * expected.norm());
    EXPECT_LT((w.linearMomentum(id) - Vec3(0, 0, 0.5f)).norm(), 1e-6f);
    // A force that would do the same within one step is refused too; setVelocity beyond the
    // limit as well.
    EXPECT_THROW(w.applyForce(id, Vec3(0, 0, 4 / kDt), Vec3(3, 0, 0)), Error);
    EXPECT_THROW(w.setVelocity(id, Vec3::Zero(), Vec3(0, 2e3f, 0)), Error);
    // An impulse that slows a spinning body is never refused.
    w.applyImpulse(id, Vec3(0, 0, -0.4f), Vec3(1, 0, 0));
    EXPECT_LT(w.angularVelocity(id).norm(), expected.norm());
  }
}

// Seed 5000101: a needle (a rigid fragment of 7 particles, inertia 8.4e-7 kg m^2 about its
// axis) took an impulse beside its axis and was switched to particles in the same step:
// 3.7e7 rad/s about the axis. rigidToCluster's momentum sum carries omega x sum m_i r_i, zero in
// exact arithmetic but ~1e-9 kg m with float offsets: |dp| 0.076 of 13.8. Here a 1 m x 2 cm x
// 2 cm rod (I_x = 6.7e-5 kg m^2): the impulse that would spin it at 15,000 rad/s is refused,
// one within the limit switches with its momentum.
TEST(FoundBugs, ImpulseBesideANeedleThenSwitchConservesMomentum) {
  HybridWorld w = freeSpace();
  BodyDef d;
  d.shape = bridge::ShapeDesc::box(Vec3(0.5f, 0.01f, 0.01f));
  d.mass = 1.0f;
  d.cluster.particleRadius = 0.005f;
  d.cluster.maxParticles = 100000;
  d.policies.budget = false;
  const BodyId id = w.createBody(d);
  const std::uint64_t before = w.stateHash();
  // 2 N s along z, 0.5 m off the rod's axis (x): 1 N m s about x.
  EXPECT_THROW(w.applyImpulse(id, Vec3(0, 0, 2), Vec3(0.1f, 0.5f, 0)), Error);
  EXPECT_EQ(w.stateHash(), before);
  // 0.1 N s: 750 rad/s about x, within the limit.
  w.applyImpulse(id, Vec3(0, 0, 0.1f), Vec3(0.1f, 0.5f, 0));
  EXPECT_GT(w.angularVelocity(id).norm(), 700.0f);
  w.requestSwitch(id, Representation::Particles);
  const HybridStepReport& r = w.step();
  ASSERT_EQ(r.switches.size(), 1u);
  const bridge::ConversionReport& c = r.switches[0].report;
  // The bridge's bounds for an exact conversion (api_driver.cpp, checkSwitch): float rounding of
  // the particle sums, 1e-4 relative (linear) and 1e-3 (angular), absolute floor 1e-5.
  const double p = c.linearMomentumBefore.norm(), l = c.angularMomentumBefore.norm();
  EXPECT_LE((c.linearMomentumAfter - c.linearMomentumBefore).norm(), 1e-4 * p + 1e-5);
  EXPECT_LE((c.angularMomentumAfter - c.angularMomentumBefore).norm(), 1e-3 * l + 1e-5);
}

}  // namespace
}  // namespace chimera
