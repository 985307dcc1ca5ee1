// Constraints inside a world, tested as physics: momentum of isolated groups, a pendulum's
// period, an XPBD spring's frequency, a rigid cluster in free flight, fracture, attachments.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "pbd_fixtures.h"

namespace chimera::pbd {
namespace {

using test::cube;

float uniform(std::mt19937& rng, float lo, float hi) {
  return lo + (hi - lo) * static_cast<float>(rng() >> 8) / static_cast<float>(1u << 24);
}

WorldSettings zeroGravity(int substeps = 10) {
  WorldSettings s;
  s.gravity = Vec3::Zero();
  s.substeps = substeps;
  return s;
}

float relErr(const Vec3& a, const Vec3& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-12f);
}

// Internal constraints exert equal and opposite corrections (sum m_i grad_i C = 0), so an
// isolated group keeps its linear momentum. The solver derives velocities from the intended
// corrections rather than from differences of rounded positions, so the bound is rounding of
// the corrections themselves: 1e-5 relative after 10 steps (measured: ~2e-7).
// Angular momentum: each projection is central at the positions it sees (checked exactly in
// test_projections.cpp), but position-based integration itself loses angular momentum at first
// order in h when hard constraints turn velocities (L changes by -sum m_i v_i x corr_i per
// sub-step). That loss is bounded here at 1%/10 steps for a violently moving random cluster
// (measured: 0.35%); rigid clusters carry L exactly (next test).
GroupDef randomCluster(std::mt19937& rng, int n) {
  GroupDef def;
  for (int i = 0; i < n; ++i) {
    ParticleDef p;
    p.position =
        Vec3(uniform(rng, -0.5f, 0.5f), uniform(rng, -0.5f, 0.5f), uniform(rng, -0.5f, 0.5f));
    p.velocity = Vec3(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1));
    p.mass = uniform(rng, 0.5f, 2.0f);
    def.particles.push_back(p);
  }
  for (std::uint32_t i = 0; i + 1 < static_cast<std::uint32_t>(n); ++i) {
    def.distances.push_back({i, i + 1, -1.0f, DistanceKind::Equal, 1e-4f});
    if (i + 3 < static_cast<std::uint32_t>(n))
      def.distances.push_back({i, i + 3, -1.0f, DistanceKind::AtMost, 0.0f});
  }
  def.shapeMatches.push_back({{0, 2, 4, 6, 8, 10}, 0.5f});
  def.volumes.push_back({{1, 3, 5, 7}});
  def.volumes.push_back({{2, 5, 9, 11}, std::numeric_limits<float>::quiet_NaN(), 1e-3f});
  return def;
}

TEST(InternalConstraints, KeepLinearMomentumOfAnIsolatedGroup) {
  std::mt19937 rng(42);
  ParticleWorld world(zeroGravity());
  const GroupHandle g = world.addGroup(randomCluster(rng, 12));
  const Vec3 p0 = world.linearMomentum(g);
  const Vec3 l0 = world.angularMomentum(g, Vec3::Zero());
  for (int s = 0; s < 10; ++s) world.step(1.0f / 60.0f);
  EXPECT_LT(relErr(world.linearMomentum(g), p0), 1e-5f);
  EXPECT_LT(relErr(world.angularMomentum(g, Vec3::Zero()), l0), 1e-2f);
}

// Started at rest with every constraint violated, the corrections are the only motion: the
// momenta they create must vanish relative to their own scale sum m_i |v_i| (and
// sum m_i |x_i| |v_i|). One sub-step, so the first-order integration loss above is absent.
// Linear: 1e-5 (rounding). Angular: each projection is exactly central, but Gauss-Seidel
// projects later constraints at positions moved by earlier ones, which leaves
// -sum_{j<k} m corr_j x corr_k: second order, so the relative error must fall in proportion to
// the violation (bounded at 0.5% for 2%, and 10x smaller for 0.2%).
float angularErrorFromRest(float violation) {
  std::mt19937 rng(9);
  GroupDef def = randomCluster(rng, 12);
  for (ParticleDef& p : def.particles) p.velocity = Vec3::Zero();
  auto x = [&](std::uint32_t i) { return def.particles[i].position; };
  const float keep = 1.0f - violation;
  for (DistanceDef& d : def.distances) d.restLength = keep * (x(d.a) - x(d.b)).norm();
  for (VolumeDef& v : def.volumes)
    v.restVolume = keep * tetraVolume(x(v.p[0]), x(v.p[1]), x(v.p[2]), x(v.p[3]));
  ParticleWorld world(zeroGravity(1));
  const GroupHandle g = world.addGroup(def);
  // Deform the shape-matched particles too.
  std::vector<Vec3> moved(world.positions(g).begin(), world.positions(g).end());
  for (std::uint32_t i : {0u, 4u}) moved[i] *= 1.0f + violation;
  world.setPositions(g, moved);
  world.step(1.0f / 600.0f);
  float scaleP = 0.0f, scaleL = 0.0f;
  for (std::uint32_t i = 0; i < world.particleCount(g); ++i) {
    scaleP += world.masses(g)[i] * world.velocities(g)[i].norm();
    scaleL += world.masses(g)[i] * world.positions(g)[i].norm() * world.velocities(g)[i].norm();
  }
  EXPECT_GT(scaleP, 0.0f);  // the constraints really moved the particles
  EXPECT_LT(world.linearMomentum(g).norm() / scaleP, 1e-5f);
  return world.angularMomentum(g, Vec3::Zero()).norm() / scaleL;
}

TEST(InternalConstraints, CorrectionsFromRestCarryNoNetMomentum) {
  const float coarse = angularErrorFromRest(0.02f), fine = angularErrorFromRest(0.002f);
  EXPECT_LT(coarse, 5e-3f);
  EXPECT_LT(fine, 5e-4f);
  EXPECT_LT(fine, coarse / 5.0f);
}

TEST(InternalConstraints, RigidShapeMatchingKeepsMomentum) {
  ParticleWorld world(zeroGravity());
  const GroupHandle g = world.addGroup(
      cube(3, 0.05f, Vec3(0.1f, 0.2f, 0.3f), 2.0f, 1.0f, Vec3(1, -2, 0.5f), Vec3(3, 1, -2)));
  const Vec3 p0 = world.linearMomentum(g), l0 = world.angularMomentum(g, Vec3::Zero());
  for (int s = 0; s < 10; ++s) world.step(1.0f / 60.0f);
  EXPECT_LT(relErr(world.linearMomentum(g), p0), 1e-5f);
  EXPECT_LT(relErr(world.angularMomentum(g, Vec3::Zero()), l0), 1e-5f);
}

// A simple pendulum of length L released at 10 degrees: T = 4 sqrt(L/g) K(sin(theta0/2)).
// Tolerance 1% (the issue's): XPBD's implicit projection damps and detunes slightly.
TEST(Pendulum, PeriodMatchesTheExactValue) {
  const float len = 1.0f, theta0 = 10.0f * std::numbers::pi_v<float> / 180.0f;
  GroupDef def;
  ParticleDef pivot;
  pivot.pinned = true;
  ParticleDef bob;
  bob.position = Vec3(len * std::sin(theta0), -len * std::cos(theta0), 0);
  def.particles = {pivot, bob};
  def.distances.push_back({0, 1, len});
  ParticleWorld world;
  const GroupHandle g = world.addGroup(def);
  const float dt = 1.0f / 60.0f;
  std::vector<double> crossings;  // times the bob crosses x = 0 going the same way
  float prevX = world.positions(g)[1].x();
  for (int s = 1; s <= 60 * 12 && crossings.size() < 5; ++s) {
    world.step(dt);
    const float x = world.positions(g)[1].x();
    if (prevX > 0 && x <= 0) crossings.push_back((s - 1 + prevX / (prevX - x)) * dt);
    prevX = x;
  }
  ASSERT_GE(crossings.size(), 5u);
  const double measured = (crossings.back() - crossings.front()) / (crossings.size() - 1);
  const double exact = 4.0 * std::sqrt(len / 9.81) * test::ellipticK(std::sin(theta0 / 2));
  EXPECT_NEAR(measured / exact, 1.0, 0.01) << "measured " << measured << " exact " << exact;
  // The rod stays at its length (hard constraint): residual below 1e-4 m.
  EXPECT_NEAR((world.positions(g)[1] - world.positions(g)[0]).norm(), len, 1e-4f);
}

// XPBD spring: compliance alpha = 1/k gives omega = sqrt(k/m) whatever the sub-step count.
// Tolerance 2% (the issue's); the discretisation error is about (omega h)^2 / 12 < 0.2%.
class XpbdSpring : public ::testing::TestWithParam<int> {};

TEST_P(XpbdSpring, FrequencyMatchesSqrtKOverMIndependentOfSubsteps) {
  const float k = 400.0f, m = 2.0f, rest = 1.0f;
  GroupDef def;
  ParticleDef anchor;
  anchor.pinned = true;
  ParticleDef mass;
  mass.mass = m;
  mass.position = Vec3(rest + 0.1f, 0, 0);
  def.particles = {anchor, mass};
  def.distances.push_back({0, 1, rest, DistanceKind::Equal, 1.0f / k});
  ParticleWorld world(zeroGravity(GetParam()));
  const GroupHandle g = world.addGroup(def);
  const float dt = 1.0f / 60.0f;
  std::vector<double> crossings;
  float prev = world.positions(g)[1].x() - rest;
  for (int s = 1; s <= 600 && crossings.size() < 6; ++s) {
    world.step(dt);
    const float u = world.positions(g)[1].x() - rest;
    if (prev > 0 && u <= 0) crossings.push_back((s - 1 + prev / (prev - u)) * dt);
    prev = u;
  }
  ASSERT_GE(crossings.size(), 6u);
  const double period = (crossings.back() - crossings.front()) / (crossings.size() - 1);
  const double expected = 2.0 * std::numbers::pi / std::sqrt(k / m);
  EXPECT_NEAR(period / expected, 1.0, 0.02) << GetParam() << " sub-steps";
}

INSTANTIATE_TEST_SUITE_P(Substeps, XpbdSpring, ::testing::Values(4, 8, 16));

// A rigid cluster thrown and spinning: the centre of mass follows x0 + v0 t + g t^2 / 2 and
// the angular momentum about it is kept. The predictor is exact for constant acceleration, so
// the 1e-4 m bound is rounding; 1e-3 relative on L covers the rotation fit's tolerance.
TEST(RigidCluster, FreeFlightIsBallisticAndKeepsAngularMomentum) {
  const Vec3 x0(0, 2, 0), v0(2, 5, -1), omega(2, 7, 3);
  ParticleWorld world;
  const GroupHandle g = world.addGroup(cube(3, 0.05f, x0, 1.5f, 1.0f, v0, omega));
  const Vec3 l0 = world.angularMomentum(g);
  const float dt = 1.0f / 60.0f;
  for (int s = 0; s < 120; ++s) world.step(dt);
  const float t = 2.0f;
  const Vec3 expected = x0 + v0 * t + 0.5f * t * t * world.settings().gravity;
  EXPECT_LT((world.centerOfMass(g) - expected).norm(), 1e-4f);
  EXPECT_LT(relErr(world.angularMomentum(g), l0), 1e-3f);
  EXPECT_LT(world.shapeMatchResidual(g, 0), 1e-8f);  // still rigid
}

TEST(SoftCluster, ComesBackToItsRestShape) {
  ParticleWorld world(zeroGravity());
  GroupDef def = cube(3, 0.05f, Vec3::Zero(), 1.0f, 0.3f);
  const GroupHandle g = world.addGroup(def);
  std::vector<Vec3> x(world.positions(g).begin(), world.positions(g).end());
  for (Vec3& p : x) p.x() *= 1.5f;  // stretch
  world.setPositions(g, x);
  EXPECT_GT(world.shapeMatchResidual(g, 0), 1e-3f);
  for (int s = 0; s < 30; ++s) world.step(1.0f / 60.0f);
  EXPECT_LT(world.shapeMatchResidual(g, 0), 1e-8f);
}

TEST(Fracture, LinkBreaksOnForceAndIsReportedOnce) {
  // A 10 kg particle hanging from a pinned one by a link that holds 50 N: it must break
  // (weight 98.1 N), and the report gives the force.
  GroupDef def;
  ParticleDef top;
  top.pinned = true;
  ParticleDef weight;
  weight.mass = 10.0f;
  weight.position = Vec3(0, -1, 0);
  def.particles = {top, weight};
  DistanceDef link{0, 1, 1.0f};
  link.breakForce = 50.0f;
  def.distances.push_back(link);
  ParticleWorld world;
  const GroupHandle g = world.addGroup(def);
  const StepReport& r = world.step(1.0f / 60.0f);
  ASSERT_EQ(r.brokenLinks.size(), 1u);
  EXPECT_EQ(r.brokenLinks[0].group, g);
  EXPECT_EQ(r.brokenLinks[0].constraint, 0u);
  EXPECT_GT(r.brokenLinks[0].force, 50.0f);
  EXPECT_TRUE(world.isBroken(g, 0));
  const StepReport& r2 = world.step(1.0f / 60.0f);
  EXPECT_TRUE(r2.brokenLinks.empty());
  for (int s = 0; s < 30; ++s) world.step(1.0f / 60.0f);
  EXPECT_LT(world.positions(g)[1].y(), -1.5f);  // falling freely
}

TEST(Fracture, LinkHoldsBelowItsThresholdAndReportsItsForce) {
  GroupDef def;
  ParticleDef top;
  top.pinned = true;
  ParticleDef weight;
  weight.mass = 10.0f;
  weight.position = Vec3(0, -1, 0);
  def.particles = {top, weight};
  DistanceDef link{0, 1, 1.0f};
  link.breakForce = 200.0f;
  def.distances.push_back(link);
  ParticleWorld world;
  const GroupHandle g = world.addGroup(def);
  for (int s = 0; s < 60; ++s) EXPECT_TRUE(world.step(1.0f / 60.0f).brokenLinks.empty());
  // Hanging at rest, the rod carries the weight m g: lambda / h^2 estimates it within 1%.
  EXPECT_NEAR(world.distanceForce(g, 0), 98.1f, 1.0f);
}

// The fast sweep's lambdas stay in the sweep's own array after a step and are copied back to
// the constraints only before the constraint arrays change (src/README.md, "Data layout"): a
// group added or removed, and the compaction, must leave every other link's force with its link.
GroupDef hangingWeight(float mass, float x) {
  GroupDef def;
  ParticleDef top;
  top.pinned = true;
  top.position = Vec3(x, 0, 0);
  ParticleDef weight;
  weight.mass = mass;
  weight.position = Vec3(x, -1, 0);
  def.particles = {top, weight};
  def.distances.push_back(DistanceDef{0, 1, 1.0f});  // hard and unbreakable: the fast sweep
  def.collideWithGroups = false;
  return def;
}

TEST(Fracture, LinkForcesStayWithTheirLinksWhenGroupsComeAndGo) {
  ParticleWorld world;
  const GroupHandle a = world.addGroup(hangingWeight(1.0f, 0.0f));
  const GroupHandle b = world.addGroup(hangingWeight(2.0f, 1.0f));
  const GroupHandle c = world.addGroup(hangingWeight(3.0f, 2.0f));
  for (int s = 0; s < 60; ++s) world.step(1.0f / 60.0f);
  // Each weight hangs at rest from its rod: the force is m g within 1 % (as for the breakable
  // link above), so a force read from another group's link (1, 2, 3 kg) is off by >= 33 %.
  const float g = 9.81f;
  EXPECT_NEAR(world.distanceForce(a, 0), 1.0f * g, 0.01f * 1.0f * g);
  EXPECT_NEAR(world.distanceForce(b, 0), 2.0f * g, 0.01f * 2.0f * g);
  EXPECT_NEAR(world.distanceForce(c, 0), 3.0f * g, 0.01f * 3.0f * g);
  const float fb = world.distanceForce(b, 0), fc = world.distanceForce(c, 0);
  // Nothing has stepped since: the same bits after each change.
  world.removeGroup(a);
  EXPECT_EQ(world.distanceForce(b, 0), fb);
  world.compact();  // b and c move down over a
  EXPECT_EQ(world.distanceForce(b, 0), fb);
  EXPECT_EQ(world.distanceForce(c, 0), fc);
  const GroupHandle d = world.addGroup(hangingWeight(4.0f, 3.0f));
  EXPECT_EQ(world.distanceForce(b, 0), fb);
  EXPECT_EQ(world.distanceForce(c, 0), fc);
  EXPECT_EQ(world.distanceForce(d, 0), 0.0f);  // never solved
  for (int s = 0; s < 60; ++s) world.step(1.0f / 60.0f);
  // And after steps with the new layout (a rebuild of the sweep's arrays).
  world.removeGroup(b);
  const GroupHandle e = world.addGroup(hangingWeight(5.0f, 4.0f));
  EXPECT_NEAR(world.distanceForce(c, 0), 3.0f * g, 0.01f * 3.0f * g);
  EXPECT_NEAR(world.distanceForce(d, 0), 4.0f * g, 0.01f * 4.0f * g);
  EXPECT_EQ(world.distanceForce(e, 0), 0.0f);
  for (int s = 0; s < 60; ++s) world.step(1.0f / 60.0f);
  EXPECT_NEAR(world.distanceForce(c, 0), 3.0f * g, 0.01f * 3.0f * g);
  EXPECT_NEAR(world.distanceForce(d, 0), 4.0f * g, 0.01f * 4.0f * g);
  EXPECT_NEAR(world.distanceForce(e, 0), 5.0f * g, 0.01f * 5.0f * g);
}

TEST(Fracture, LinkBreaksOnStrain) {
  GroupDef def;
  ParticleDef a, b;
  b.position = Vec3(1, 0, 0);
  def.particles = {a, b};
  DistanceDef link{0, 1, 1.0f, DistanceKind::Equal, 1e-2f};  // soft
  link.breakStrain = 0.2f;
  def.distances.push_back(link);
  ParticleWorld world(zeroGravity());
  const GroupHandle g = world.addGroup(def);
  world.setVelocities(g, std::vector<Vec3>{Vec3(-20, 0, 0), Vec3(20, 0, 0)});
  bool broke = false;
  for (int s = 0; s < 10 && !broke; ++s) broke = !world.step(1.0f / 60.0f).brokenLinks.empty();
  EXPECT_TRUE(broke);
  EXPECT_TRUE(world.isBroken(g, 0));
}

TEST(Attachment, PullsAParticleToAMovingTarget) {
  GroupDef def;
  def.particles.push_back(ParticleDef{});
  def.attachments.push_back({0, Vec3(0, 0, 0)});
  ParticleWorld world;
  const GroupHandle g = world.addGroup(def);
  world.setAttachmentTarget(g, 0, Vec3(0.5f, 1, 0));
  world.step(1.0f / 60.0f);
  EXPECT_LT((world.positions(g)[0] - Vec3(0.5f, 1, 0)).norm(), 1e-5f);  // hard: exact
}

TEST(GeneralConstraint, UserConstraintKeepsParticleOnASphere) {
  // C = |x| - 1 = 0 given as a general constraint.
  GroupDef def;
  ParticleDef p;
  p.position = Vec3(1, 0, 0);
  p.velocity = Vec3(0, 3, 0);
  def.particles.push_back(p);
  def.generals.push_back({{0}, [](std::span<const Vec3> x, std::span<Vec3> grad) {
                            grad[0] = x[0].normalized();
                            return x[0].norm() - 1.0f;
                          }});
  ParticleWorld world(zeroGravity());
  const GroupHandle g = world.addGroup(def);
  for (int s = 0; s < 60; ++s) world.step(1.0f / 60.0f);
  EXPECT_NEAR(world.positions(g)[0].norm(), 1.0f, 1e-5f);
  // Circular motion at 3 m/s keeps its speed up to PBD's small numerical damping (< 2%).
  EXPECT_NEAR(world.velocities(g)[0].norm(), 3.0f, 0.06f);
}

TEST(ShapeMatching, CoplanarAndCollinearClustersTrackRotation) {
  for (int rows : {3, 1}) {  // 3 x 3 plane, then a line of 3
    GroupDef def;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < rows; ++j) {
        ParticleDef p;
        p.position = Vec3(0.1f * i, 0, 0.1f * j);
        p.velocity = Vec3(0, 0, 0);
        def.particles.push_back(p);
      }
    def.shapeMatches.push_back({{}, 1.0f});
    ParticleWorld world(zeroGravity());
    const GroupHandle g = world.addGroup(def);
    // Spin about the axis normal to the particles' extent.
    std::vector<Vec3> v;
    const Vec3 c = world.centerOfMass(g);
    for (const Vec3& x : world.positions(g)) v.push_back(Vec3(0, 1.5f, 0).cross(x - c));
    world.setVelocities(g, v);
    for (int s = 0; s < 60; ++s) world.step(1.0f / 60.0f);
    for (const Vec3& x : world.positions(g)) EXPECT_TRUE(x.allFinite());
    // After 1 s at 1.5 rad/s about Y the cluster has turned by 1.5 rad, within 2%.
    const Quat q = world.shapeMatchRotation(g, 0);
    const float angle = Eigen::AngleAxisf(q).angle();
    EXPECT_NEAR(angle, 1.5f, 0.03f) << rows << " rows";
    EXPECT_LT(world.shapeMatchResidual(g, 0), 1e-8f);
  }
}

}  // namespace
}  // namespace chimera::pbd
