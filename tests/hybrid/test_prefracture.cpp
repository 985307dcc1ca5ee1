// Voronoi pre-fracture in a HybridWorld: a hard hit cracks a pre-fractured slab into at most its
// pieces, a weak one breaks nothing.
#include "hybrid_fixtures.h"

#include <set>

namespace chimera::test {
namespace {

constexpr std::uint32_t kPieces = 4;

// The test slab of Policies.FastProjectileFractures... (0.6 x 0.6 x 0.2 m, 4 kg, particles),
// pre-fractured into 4 pieces: links inside a piece break at strain 0.5, which a 20 m/s ball
// does not reach, links across pieces at 0.2 x 0.5 = 0.1 (at 0.02 and 0.05 a 1 m/s ball
// already broke 14 and 2 links).
BodyDef preFracturedSlab() {
  BodyDef d = breakableSlab(4.0f, Vec3::Zero());
  d.cluster.breakStrain = 0.5f;
  d.cluster.preFracture.pieces = kPieces;
  d.cluster.preFracture.weakening = 0.2f;
  return d;
}

struct Shot {
  std::vector<FractureEvent> fractures;
  double commandsEnergy = 0.0;  // the ledger's stage 1 entry of the fracture's step, J
  double kineticBefore = 0.0;   // the slab's kinetic energy at the end of the step before, J
  std::vector<double> pieceMass;
  std::vector<double> fragmentMass;
  std::uint32_t brokenLinks = 0;
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero(), pEnd = Eigen::Vector3d::Zero();
};

Shot shoot(float speed) {
  HybridSettings s;
  s.gravity = Vec3::Zero();
  HybridWorld w(s);
  const BodyId target = w.createBody(preFracturedSlab());
  const auto t = w.clusterTemplate(target);
  Shot out;
  out.pieceMass.assign(kPieces, 0.0);
  for (std::size_t i = 0; i < t->size(); ++i) out.pieceMass[t->pieces[i]] += t->masses[i];
  BodyDef p = boxDef(Vec3::Constant(0.1f), 2.0f, Vec3(0.05f, 0.05f, -1.0f));
  p.shape = bridge::ShapeDesc::sphere(0.1f);
  p.linearVelocity = Vec3(0, 0, speed);
  w.createBody(p);
  out.p0 = totalMomentum(w);
  double ke = 0.0;
  for (int i = 0; i < 120 && out.fractures.empty(); ++i) {
    if (w.contains(target)) {
      ke = w.kineticEnergy(target);
      out.brokenLinks = 0;
      for (std::uint32_t l = 0; l < t->links.size(); ++l)
        out.brokenLinks += w.particleWorld().isBroken(w.particleGroup(target), l);
    }
    const HybridStepReport& r = w.step();
    for (const FractureEvent& e : r.fractures) out.fractures.push_back(e);
    if (!out.fractures.empty()) {
      out.commandsEnergy = r.energy.commands;
      out.kineticBefore = ke;
      for (BodyId f : out.fractures.front().fragments) out.fragmentMass.push_back(w.mass(f));
    }
  }
  out.pEnd = totalMomentum(w);
  return out;
}

// Hit at 20 m/s: the slab fractures into more than one and at most 4 fragments, each the union
// of whole pieces (its mass is the mass of a set of pieces, to float rounding: 1e-5 relative);
// momenta across the fracture as in
// Policies.FastProjectileFracturesABreakableBodyFragmentMomentaAddUp (linear 1e-4, angular 1e-3
// relative) and the world's momentum after it (1e-4); the fracture (stage 1) gains no energy: the
// fragments' rigid kinetic energy is at most the particles' (bridge/README.md), to 1e-6 of the
// slab's kinetic energy (float state rounding).
TEST(PreFractureHybrid, HardHitBreaksIntoAtMostThePieces) {
  const Shot s = shoot(20.0f);
  ASSERT_FALSE(s.fractures.empty()) << "the slab never fractured";
  const FractureEvent& e = s.fractures.front();
  std::printf("[ prefrac ] %zu fragments (of %u pieces), commands %.3g J, slab KE %.3g J\n",
              e.fragments.size(), kPieces, s.commandsEnergy, s.kineticBefore);
  EXPECT_GE(e.fragments.size(), 2u);
  EXPECT_LE(e.fragments.size(), std::size_t(kPieces));
  for (double m : s.fragmentMass) {
    bool union_ = false;
    for (unsigned mask = 1; mask < (1u << kPieces); ++mask) {
      double sum = 0.0;
      for (std::uint32_t k = 0; k < kPieces; ++k)
        if (mask & (1u << k)) sum += s.pieceMass[k];
      union_ |= std::abs(sum - m) <= 1e-5 * m;
    }
    EXPECT_TRUE(union_) << "fragment of " << m << " kg is not a union of pieces";
  }
  const double dp =
      (e.linearMomentumAfter - e.linearMomentumBefore).norm() / e.linearMomentumBefore.norm();
  const double dl = (e.angularMomentumAfter - e.angularMomentumBefore).norm() /
                    std::max(e.angularMomentumBefore.norm(), 1e-3);
  EXPECT_LE(dp, 1e-4);
  EXPECT_LE(dl, 1e-3);
  EXPECT_LE((s.pEnd - s.p0).norm() / s.p0.norm(), 1e-4);
  EXPECT_LE(s.commandsEnergy, 1e-6 * s.kineticBefore);
}

// Hit at 1 m/s: no link breaks (the strain stays below 0.1 across pieces) and the slab does
// not fracture in 2 s.
TEST(PreFractureHybrid, WeakHitBreaksNothing) {
  const Shot s = shoot(1.0f);
  EXPECT_TRUE(s.fractures.empty());
  EXPECT_EQ(s.brokenLinks, 0u);
}

}  // namespace
}  // namespace chimera::test
