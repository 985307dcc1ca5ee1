// Energy as physics: closed boxes with restitution up to 1 never gain energy, and a free rigid
// cluster keeps both its angular momentum and its kinetic energy (torque-free precession and
// the intermediate-axis flip of Euler's equations).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pbd_fixtures.h"

namespace chimera::pbd {
namespace {

constexpr float kDt = 1.0f / 60.0f;

struct BoxCase {
  float restitution, gravity, friction;
  int content;  // 0: rigid clusters, 1: free particles, 2: both
  int steps;
};

std::string caseName(const testing::TestParamInfo<BoxCase>& info) {
  const BoxCase& c = info.param;
  const char* content[] = {"Clusters", "Particles", "Mixed"};
  return std::string(content[c.content]) + "_e" + std::to_string(int(c.restitution * 100)) +
         (c.gravity > 0 ? "_gravity" : "_zeroG") + (c.friction > 0 ? "_friction" : "_frictionless");
}

// Kinetic + potential energy of every group (potential from the box floor at y = 0), J.
double energy(const ParticleWorld& w) {
  double e = 0.0;
  for (GroupHandle g : w.groups()) {
    const auto x = w.positions(g), v = w.velocities(g);
    const auto m = w.masses(g);
    for (std::size_t i = 0; i < x.size(); ++i)
      e += 0.5 * m[i] * v[i].squaredNorm() - m[i] * w.settings().gravity.dot(x[i]);
  }
  return e;
}

// Eight bodies with random velocities and spins (up to 3 m/s, 3 rad/s) in a closed 2 m box of
// six static planes, every material with the case's restitution and friction. Over the whole
// run the energy never exceeds its start by more than 1 % (the bound) at any step.
// Before the fix (approach velocities taken at the sub-step's old contact points, explicit
// free rotation) the frictionless zero-g box with e = 0.99 grew ~14x in 1000 steps.
class ClosedBox : public testing::TestWithParam<BoxCase> {};

TEST_P(ClosedBox, NeverGainsEnergy) {
  const BoxCase c = GetParam();
  WorldSettings s;
  s.gravity = Vec3(0, -c.gravity, 0);
  ParticleWorld world(s);
  const Material m{c.friction, c.friction, c.restitution};
  world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f, m));
  world.addCollider(Collider::plane(-Vec3::UnitY(), -2.0f, m));
  for (int axis : {0, 2}) {
    world.addCollider(Collider::plane(Vec3::Unit(axis), -1.0f, m));
    world.addCollider(Collider::plane(-Vec3::Unit(axis), -1.0f, m));
  }
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int b = 0; b < 8; ++b) {
    const Vec3 centre(-0.5f + (b & 1), 0.5f + ((b >> 1) & 1), -0.5f + ((b >> 2) & 1));
    const Vec3 v = 3.0f * Vec3(u(rng), u(rng), u(rng));
    const Vec3 omega = 3.0f * Vec3(u(rng), u(rng), u(rng));
    GroupDef def;
    if (c.content == 0 || (c.content == 2 && b % 2 == 0)) {
      def = test::cube(3, 0.05f, centre, 1.0f, 1.0f, v, omega);
    } else {
      for (int i = 0; i < 8; ++i) {
        ParticleDef p;
        p.position = centre + 0.3f * Vec3(u(rng), u(rng), u(rng));
        p.velocity = 3.0f * Vec3(u(rng), u(rng), u(rng));
        p.mass = 0.125f;
        def.particles.push_back(p);
      }
    }
    def.material = m;
    world.addGroup(def);
  }
  const double e0 = energy(world);
  double worst = 0.0;
  int worstStep = 0;
  for (int step = 1; step <= c.steps; ++step) {
    world.step(kDt);
    ASSERT_TRUE(world.isQuarantined(world.groups()[0]) == false);
    const double rise = (energy(world) - e0) / e0;
    if (rise > worst) worst = rise, worstStep = step;
  }
  EXPECT_LE(worst, 0.01) << "largest rise at step " << worstStep;
}

INSTANTIATE_TEST_SUITE_P(
    Restitution, ClosedBox,
    testing::Values(BoxCase{1.0f, 0.0f, 0.0f, 0, 10000}, BoxCase{1.0f, 0.0f, 0.0f, 1, 10000},
                    BoxCase{1.0f, 0.0f, 0.0f, 2, 10000}, BoxCase{0.99f, 0.0f, 0.0f, 2, 10000},
                    BoxCase{1.0f, 9.81f, 0.0f, 2, 10000}, BoxCase{0.99f, 9.81f, 0.0f, 2, 10000},
                    BoxCase{1.0f, 0.0f, 0.5f, 2, 10000}, BoxCase{1.0f, 9.81f, 0.5f, 2, 10000}),
    caseName);

// Euler's equations of a torque-free body in its principal frame, integrated with RK4 at a
// step 100x finer than the solver's sub-step: the reference for the flip time.
void eulerRate(const Vec3& inertia, const Eigen::Vector3d& w, Eigen::Vector3d* out) {
  (*out)[0] = (inertia[1] - inertia[2]) * w[1] * w[2] / inertia[0];
  (*out)[1] = (inertia[2] - inertia[0]) * w[2] * w[0] / inertia[1];
  (*out)[2] = (inertia[0] - inertia[1]) * w[0] * w[1] / inertia[2];
}

double eulerFlipTime(const Vec3& inertia, Eigen::Vector3d w) {
  const double h = 1.0 / 60000.0;
  const double sign = w[1] > 0 ? 1.0 : -1.0;
  for (double t = 0.0; t < 60.0; t += h) {
    Eigen::Vector3d k1, k2, k3, k4;
    eulerRate(inertia, w, &k1);
    eulerRate(inertia, w + 0.5 * h * k1, &k2);
    eulerRate(inertia, w + 0.5 * h * k2, &k3);
    eulerRate(inertia, w + h * k3, &k4);
    w += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    if (w[1] * sign < 0.0) return t + h;
  }
  return -1.0;
}

// A 2 x 4 x 7 lattice (three distinct principal moments, y the intermediate axis) spun about
// y with a 1 % perturbation, in zero gravity, for 10 s.
class FreeRotation : public testing::TestWithParam<float> {};

TEST_P(FreeRotation, KeepsAngularMomentumAndEnergyAndFlipsOnTime) {
  const float spin = GetParam();
  WorldSettings s;
  s.gravity = Vec3::Zero();
  ParticleWorld world(s);
  GroupDef def;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 7; ++k) {
        ParticleDef p;
        p.position = 0.1f * Vec3(i - 0.5f, j - 1.5f, k - 3.0f);
        p.mass = 1.0f / 56.0f;
        def.particles.push_back(p);
      }
  const Vec3 omega0(0.01f * spin, spin, 0.01f * spin);
  Vec3 inertia = Vec3::Zero();
  for (ParticleDef& p : def.particles) {
    p.velocity = omega0.cross(p.position);
    for (int a = 0; a < 3; ++a)
      inertia[a] += p.mass * (p.position.squaredNorm() - p.position[a] * p.position[a]);
  }
  def.shapeMatches.push_back({{}, 1.0f});
  const GroupHandle g = world.addGroup(def);
  const double e0 = world.kineticEnergy(g);
  const Vec3 l0 = world.angularMomentum(g);
  const double flipExpected = eulerFlipTime(inertia, omega0.cast<double>());
  ASSERT_GT(flipExpected, 0.0);
  double flip = -1.0, worstEnergy = 0.0;
  for (int step = 1; step <= 600 || (flip < 0 && step <= 6000); ++step) {
    world.step(kDt);
    if (step <= 600)
      worstEnergy = std::max(worstEnergy, std::fabs(world.kineticEnergy(g) / e0 - 1.0));
    const Mat3 r = world.shapeMatchRotation(g, 0).toRotationMatrix();
    // Body-frame angular velocity: I_b^-1 R^T L.
    const Vec3 wBody = (r.transpose() * world.angularMomentum(g)).cwiseQuotient(inertia);
    if (flip < 0.0 && wBody.y() < 0.0) flip = step * kDt;
    if (step == 600) {
      // Angular momentum: 1e-4 relative (float rounding of 56 particles over 6000 sub-steps).
      EXPECT_LT((world.angularMomentum(g) - l0).norm() / l0.norm(), 1e-4f);
    }
  }
  // Energy within 0.1 % over 10 s (the bound; the splitting's error is bounded and
  // measured at ~4e-5).
  EXPECT_LT(worstEnergy, 1e-3) << "spin " << spin;
  // Flip time within 2 % of Euler's equations (the bound). The first flip is
  // sampled once per step (1/60 s), which the 2 % covers for flips later than ~1 s.
  ASSERT_GT(flip, 0.0) << "spin " << spin;
  EXPECT_NEAR(flip / flipExpected, 1.0, 0.02)
      << "spin " << spin << " expected " << flipExpected << " s";
}

INSTANTIATE_TEST_SUITE_P(Spins, FreeRotation, testing::Values(2.0f, 5.0f, 20.0f));

// A deformable body (a 4x4x4 lattice of hard distance links, no shape matching) created at
// rest overlapping a static box by 4 cm, in zero gravity: pre-stabilisation moves it out as a
// whole, so nothing is stored in its links and it stays at rest. Pushing only the overlapping
// particles out stretched the links, and the sub-steps turned that into motion (measured before
// the fix: a brick overlapped 7 cm by a ball left at 16 m/s). Bound: kinetic energy below
// 1e-6 J after 2 s (float rounding of 64 particles; 4 cm of stored strain in hard links gives
// joules), no particle deeper than the pre-stabilisation tolerance, links at rest length.
TEST(TouchingStart, DeformableBodyLeavesAnOverlapWholeAndStaysAtRest) {
  WorldSettings s;
  s.gravity = Vec3::Zero();
  ParticleWorld world(s);
  world.addCollider(
      Collider::box(Vec3(0.5f, 0.5f, 0.5f), Pose{Vec3(0, -0.5f, 0), Quat::Identity()}));
  GroupDef def = test::cube(4, 0.05f, Vec3(0.1f, 0.15f - 0.04f, 0.0f), 2.0f);
  def.shapeMatches.clear();
  for (std::uint32_t a = 0; a < def.particles.size(); ++a)
    for (std::uint32_t b = a + 1; b < def.particles.size(); ++b)
      if ((def.particles[a].position - def.particles[b].position).norm() < 0.15f)
        def.distances.push_back({a, b});
  const GroupHandle g = world.addGroup(def);
  double worstKe = 0.0;
  for (int step = 0; step < 120; ++step) {
    world.step(kDt);
    worstKe = std::max(worstKe, double(world.kineticEnergy(g)));
  }
  EXPECT_LT(worstKe, 1e-6);
  const auto x = world.positions(g);
  float lowest = 1e9f;
  for (const Vec3& p : x) lowest = std::min(lowest, p.y() - 0.05f);
  EXPECT_GT(lowest, -1e-3f);  // out of the box (top face at y = 0)
  float strain = 0.0f;
  for (const DistanceDef& d : def.distances) {
    const float rest = (def.particles[d.a].position - def.particles[d.b].position).norm();
    strain = std::max(strain, std::fabs((x[d.a] - x[d.b]).norm() - rest) / rest);
  }
  EXPECT_LT(strain, 1e-4f);
}

}  // namespace
}  // namespace chimera::pbd
