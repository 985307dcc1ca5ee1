// Fracture: fragments of a cluster whose links broke.
#include "bridge_fixtures.h"

#include <algorithm>
#include <numeric>

namespace chimera::bridge::test {
namespace {

struct SpinningBar {
  std::shared_ptr<const ClusterTemplate> t;
  std::vector<Vec3> x, v;
  SpinningBar() {
    const ShapeDesc bar = ShapeDesc::box(Vec3(0.6f, 0.2f, 0.15f));
    auto st = settingsFor(0.05f, ClusterModel::DistanceNetwork);
    st.breakable = true;
    st.breakForce = 100.0f;
    t = buildClusterTemplate(bar, {6.0f, bulletLocalInertia(bar, 6.0f)}, st);
    RigidState s = movingBody(bar, 6.0f);
    const Particles p = particlesOf(rigidToCluster(*t, s));
    x = p.x;
    v = p.v;
    // Add some deterministic vibration so the parts are not simply rigid.
    Rng rng(7);
    for (Vec3& vi : v) vi += rng.vec(-0.3, 0.3);
  }
  std::vector<std::uint32_t> linksCrossing(float plane) const {
    std::vector<std::uint32_t> out;
    for (std::uint32_t l = 0; l < t->links.size(); ++l)
      if ((t->restOffsets[t->links[l].a].x() < plane) !=
          (t->restOffsets[t->links[l].b].x() < plane))
        out.push_back(l);
    return out;
  }
};

// Breaking every link across x = 0.1 (body frame) splits the bar in two; fragment masses add
// up to the parent's (1e-6 relative), each fragment carries exactly its particles' momentum and
// angular momentum (1e-5 relative), and the fragments' total linear momentum and total angular
// momentum about the origin (c_f x P_f + L_f) equal the parent's particles' (1e-5 relative).
TEST(Fragments, SplitInTwoConservesMassAndMomenta) {
  const SpinningBar bar;
  const auto frags = splitFragments(*bar.t, bar.x, bar.v, bar.linksCrossing(0.1f));
  ASSERT_EQ(frags.size(), 2u);
  double mass = 0;
  Vec3d p = Vec3d::Zero(), l = Vec3d::Zero();
  for (const Fragment& f : frags) {
    mass += f.state.mass;
    p += f.state.linearMomentum();
    l +=
        f.state.position.cast<double>().cross(f.state.linearMomentum()) + f.state.angularMomentum();
    EXPECT_LE(relErr(f.report.linearMomentumAfter, f.report.linearMomentumBefore), 1e-5);
    EXPECT_LE(relErr(f.report.angularMomentumAfter, f.report.angularMomentumBefore), 1e-5);
    EXPECT_FALSE(f.report.energyGained);
    EXPECT_EQ(f.shape.type, ShapeType::ConvexHull);
    ASSERT_NE(f.cluster, nullptr);
    EXPECT_LE(relErr(particleInertia(*f.cluster),
                     Eigen::Matrix3d(f.state.inertia.cast<double>().asDiagonal())),
              1e-5);
  }
  EXPECT_EQ(frags[0].particles.size() + frags[1].particles.size(), bar.t->size());
  // Parent totals from the particles.
  double pm = 0;
  Vec3d pp = Vec3d::Zero(), pl = Vec3d::Zero();
  for (std::size_t i = 0; i < bar.x.size(); ++i) {
    const double mi = bar.t->masses[i];
    pm += mi;
    pp += mi * bar.v[i].cast<double>();
    pl += mi * bar.x[i].cast<double>().cross(bar.v[i].cast<double>());
  }
  EXPECT_LE(relErr(mass, pm), 1e-6);
  EXPECT_LE(relErr(p, pp), 1e-5);
  EXPECT_LE(relErr(l, pl), 1e-5);
}

// No broken link: one fragment, the whole cluster.
TEST(Fragments, UnbrokenClusterIsOneFragment) {
  const SpinningBar bar;
  const auto frags = splitFragments(*bar.t, bar.x, bar.v, {});
  ASSERT_EQ(frags.size(), 1u);
  EXPECT_EQ(frags[0].particles.size(), bar.t->size());
}

// Every link broken: one fragment per particle, each a sphere with its solid-sphere inertia
// 2/5 m r^2 (well posed, finite), momentum exact.
TEST(Fragments, SingleParticleFragmentsAreSpheres) {
  const SpinningBar bar;
  std::vector<std::uint32_t> all(bar.t->links.size());
  for (std::uint32_t i = 0; i < all.size(); ++i) all[i] = i;
  const auto frags = splitFragments(*bar.t, bar.x, bar.v, all);
  ASSERT_EQ(frags.size(), bar.t->size());
  for (const Fragment& f : frags) {
    EXPECT_EQ(f.shape.type, ShapeType::Sphere);
    EXPECT_EQ(f.cluster, nullptr);
    EXPECT_NEAR(f.state.inertia.x(), 0.4f * f.state.mass * 0.05f * 0.05f, 1e-9f);
    EXPECT_TRUE(f.state.angularVelocity.allFinite());
    EXPECT_LE((f.state.linearVelocity - bar.v[f.particles[0]]).norm(), 1e-6f);
  }
}

// Minimum fragment size: the bar cut in two at x = 0.1 and, on top, every link of the three
// particles nearest the +x end broken (powder: three single-particle pieces). Kept as they are
// (minFragmentParticles 1): 5 fragments. With a minimum of 4 each single particle joins the
// largest piece it had a link to, the +x half (the only piece it touched), so 2 fragments
// remain, of the same particles as the plain cut into halves (exactly), each >= 4 particles,
// with exact mass and momenta (1e-5 relative, as above), and the merged half keeps the restored
// links in its template (more links than the half of the plain cut minus the broken ones).
// Every link broken with a minimum of 4 (powder everywhere, nothing moved): each single particle
// joins its largest linked neighbour, so the first merged pair grows and takes in the rest: one
// fragment of every particle (a body ground to powder stays whole rather than fly apart as
// spheres).
TEST(Fragments, PiecesBelowTheMinimumSizeJoinTheirLargestNeighbour) {
  SpinningBar bar;
  std::vector<std::uint32_t> order(bar.t->size());
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    return bar.t->restOffsets[a].x() > bar.t->restOffsets[b].x() ||
           (bar.t->restOffsets[a].x() == bar.t->restOffsets[b].x() && a < b);
  });
  const std::vector<std::uint32_t> powder(order.begin(), order.begin() + 3);
  std::vector<std::uint32_t> broken = bar.linksCrossing(0.1f);
  const std::vector<std::uint32_t> halves = broken;
  for (std::uint32_t l = 0; l < bar.t->links.size(); ++l)
    for (std::uint32_t p : powder)
      if (bar.t->links[l].a == p || bar.t->links[l].b == p) broken.push_back(l);
  std::sort(broken.begin(), broken.end());
  broken.erase(std::unique(broken.begin(), broken.end()), broken.end());

  const auto powdered = splitFragments(*bar.t, bar.x, bar.v, broken);
  EXPECT_EQ(powdered.size(), 5u) << "two halves and three single particles";

  auto settings = bar.t->settings;
  settings.minFragmentParticles = 4;
  auto t4 = std::make_shared<ClusterTemplate>(*bar.t);
  t4->settings = settings;
  const auto merged = splitFragments(*t4, bar.x, bar.v, broken);
  const auto cut = splitFragments(*bar.t, bar.x, bar.v, halves);
  ASSERT_EQ(merged.size(), 2u);
  ASSERT_EQ(cut.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(merged[k].particles, cut[k].particles) << k;
    EXPECT_GE(merged[k].particles.size(), 4u);
    EXPECT_LE(relErr(double(merged[k].state.mass), double(cut[k].state.mass)), 1e-6);
    EXPECT_LE(relErr(merged[k].report.linearMomentumAfter, merged[k].report.linearMomentumBefore),
              1e-5);
    EXPECT_LE(relErr(merged[k].report.angularMomentumAfter, merged[k].report.angularMomentumBefore),
              1e-5);
    ASSERT_NE(merged[k].cluster, nullptr);
    EXPECT_EQ(merged[k].cluster->links.size(), cut[k].cluster->links.size()) << "links restored";
  }

  std::vector<std::uint32_t> all(bar.t->links.size());
  std::iota(all.begin(), all.end(), 0u);
  // Pieces that flew apart stay apart: the three powder particles moved together 0.3 m off the
  // bar (more than a particle diameter beyond their links' rest lengths) join each other (still
  // side by side) but not the bar: 3 fragments, one exactly the three. Being under the minimum
  // with no neighbour to join while larger pieces exist, it is flagged debris (HybridWorld keeps
  // it as short-lived particles, never a rigid body); the halves are not.
  std::vector<Vec3> flown = bar.x;
  for (std::uint32_t p : powder) flown[p] += Vec3(0.3f, 0.0f, 0.0f);
  const auto apart = splitFragments(*t4, flown, bar.v, broken);
  ASSERT_EQ(apart.size(), 3u);
  std::vector<std::uint32_t> three = powder;
  std::sort(three.begin(), three.end());
  EXPECT_TRUE(apart[0].particles == three || apart[1].particles == three ||
              apart[2].particles == three);
  for (const Fragment& f : apart) EXPECT_EQ(f.debris, f.particles == three);
  // Every piece under the minimum and apart (nothing large to keep): none is debris, the body is
  // not turned to debris whole. The bar cut into halves with a minimum above both halves.
  auto big = std::make_shared<ClusterTemplate>(*bar.t);
  big->settings.minFragmentParticles = std::uint32_t(bar.t->size());
  std::vector<Vec3> split = bar.x;
  for (std::size_t i = 0; i < split.size(); ++i)
    if (!(bar.t->restOffsets[i].x() < 0.1f)) split[i] += Vec3(0.3f, 0.0f, 0.0f);
  const auto halvesApart = splitFragments(*big, split, bar.v, halves);
  ASSERT_EQ(halvesApart.size(), 2u);
  for (const Fragment& f : halvesApart) EXPECT_FALSE(f.debris);

  const auto chunks = splitFragments(*t4, bar.x, bar.v, all);
  ASSERT_EQ(chunks.size(), 1u);
  EXPECT_EQ(chunks[0].particles.size(), bar.t->size());
}

}  // namespace
}  // namespace chimera::bridge::test

namespace chimera::bridge::test {
namespace {

// 40 seeded random fractures: a box or a compound of lattice links, spinning, deformed (random
// displacements up to 30% of the spacing) with a random velocity field on top of the rigid
// motion, split by 1-3 random planes. A fragment's rigid motion uses its particles' own inertia
// about their centre of mass, so it is the mass-weighted projection of the velocity field onto
// rigid motions: KE_rigid <= KE_particles (Pythagoras). Bound: KE_after <= KE_before (1 + 1e-6),
// the rounding of a state stored in floats (velocities, inertia, orientation: ~1e-7 relative).
// The report's figures agree with the state's and the particles' own (1e-6 relative).
TEST(Fragments, RandomFracturesNeverGainKineticEnergy) {
  Rng rng(4242u);
  double worstGain = -1e30, worstReport = 0;
  int fragments = 0;
  for (int c = 0; c < 40; ++c) {
    SCOPED_TRACE(c);
    ShapeDesc shape =
        ShapeDesc::box(Vec3(float(rng.uniform(0.2, 0.6)), float(rng.uniform(0.15, 0.4)),
                            float(rng.uniform(0.15, 0.4))));
    if (c % 4 == 3) shape = threePartCompound();
    auto st = settingsFor(0.05f, ClusterModel::DistanceNetwork);
    st.breakable = true;
    st.breakForce = 100.0f;
    const float mass = float(rng.uniform(1.0, 30.0));
    const auto t = buildClusterTemplate(shape, {mass, bulletLocalInertia(shape, mass)}, st);
    RigidState s = movingBody(shape, mass);
    s.orientation = rng.rotation();
    s.linearVelocity = rng.vec(-5, 5);
    s.angularVelocity = rng.vec(-8, 8);
    Particles p = particlesOf(rigidToCluster(*t, s));
    for (std::size_t i = 0; i < p.x.size(); ++i) {
      p.x[i] += rng.vec(-0.03, 0.03);
      p.v[i] += rng.vec(-1.5, 1.5);
    }
    std::vector<std::uint32_t> broken;
    const int planes = 1 + int(rng.below(3));
    for (int k = 0; k < planes; ++k) {
      const Vec3 n = rng.vec(-1, 1).normalized();
      const float off = float(rng.uniform(-0.15, 0.15));
      for (std::uint32_t l = 0; l < t->links.size(); ++l)
        if ((n.dot(t->restOffsets[t->links[l].a]) < off) !=
            (n.dot(t->restOffsets[t->links[l].b]) < off))
          broken.push_back(l);
    }
    for (const Fragment& f : splitFragments(*t, p.x, p.v, broken)) {
      ++fragments;
      double ke = 0;
      for (std::uint32_t i : f.particles)
        ke += 0.5 * double(t->masses[i]) * p.v[i].cast<double>().squaredNorm();
      const double after = f.state.kineticEnergy();
      EXPECT_LE(after, ke * (1 + 1e-6));
      EXPECT_FALSE(f.report.energyGained);
      worstGain = std::max(worstGain, (after - ke) / ke);
      worstReport = std::max({worstReport, relErr(f.report.kineticEnergyBefore, ke),
                              relErr(f.report.kineticEnergyAfter, after)});
      EXPECT_LE(relErr(f.report.kineticEnergyBefore, ke), 1e-6);
      EXPECT_LE(relErr(f.report.kineticEnergyAfter, after), 1e-6);
      EXPECT_NEAR(f.report.deformationEnergy,
                  f.report.kineticEnergyBefore - f.report.kineticEnergyAfter, 1e-9 * ke);
    }
  }
  std::printf(
      "[ fragments ] %d fragments: max KE gain %.2e (relative, negative = loss), "
      "report vs recomputed %.2e\n",
      fragments, worstGain, worstReport);
}

}  // namespace
}  // namespace chimera::bridge::test
