// Voronoi pre-fracture (ClusterSettings::preFracture) and debris pieces (SmallFragments::Debris).
#include "bridge_fixtures.h"

#include <chimera/pbd/error.h>

#include <algorithm>
#include <numeric>
#include <set>

namespace chimera::bridge::test {
namespace {

ClusterSettings preFractured(std::uint32_t pieces) {
  ClusterSettings s = settingsFor(0.05f, ClusterModel::DistanceNetwork);
  s.breakable = true;
  s.breakStrain = 0.5f;
  s.preFracture.pieces = pieces;
  s.preFracture.weakening = 0.04f;
  return s;
}

const ShapeDesc kBrick = ShapeDesc::box(Vec3(0.4f, 0.2f, 0.2f));

std::uint32_t root(std::vector<std::uint32_t>& p, std::uint32_t i) {
  while (p[i] != i) i = p[i] = p[p[i]];
  return i;
}

// A brick (0.8 x 0.4 x 0.4 m, r = 5 cm) with 4 pieces: 4 seeds, every piece non-empty; each
// particle belongs to its nearest seed (distances compared in float: the rest offsets are the
// lattice points to rounding, so a tie may go either way within 1e-6 m^2); every piece is
// connected through the links inside it; a link crosses pieces exactly when its ends' pieces
// differ, and the particle group it becomes breaks at weakening x breakStrain there (exactly,
// one float product) and at breakStrain inside.
TEST(PreFracture, PiecesAreConnectedSetsOfTheParticlesNearestEachSeed) {
  const auto t =
      buildClusterTemplate(kBrick, {4.0f, bulletLocalInertia(kBrick, 4.0f)}, preFractured(4));
  ASSERT_EQ(t->pieces.size(), t->size());
  ASSERT_EQ(t->pieceSeeds.size(), 4u);
  std::vector<std::uint32_t> count(4, 0);
  for (std::size_t i = 0; i < t->size(); ++i) {
    ASSERT_LT(t->pieces[i], 4u);
    ++count[t->pieces[i]];
    const float own = (t->restOffsets[i] - t->pieceSeeds[t->pieces[i]]).squaredNorm();
    for (const Vec3& s : t->pieceSeeds)
      EXPECT_LE(own, (t->restOffsets[i] - s).squaredNorm() + 1e-6f);
  }
  for (std::uint32_t c : count) EXPECT_GT(c, 0u);
  std::printf("[ pieces  ] %zu particles in pieces of %u %u %u %u\n", t->size(), count[0], count[1],
              count[2], count[3]);
  std::vector<std::uint32_t> parent(t->size());
  std::iota(parent.begin(), parent.end(), 0u);
  std::size_t across = 0;
  for (const ClusterLink& l : t->links) {
    EXPECT_EQ(l.acrossPieces, t->pieces[l.a] != t->pieces[l.b]);
    across += l.acrossPieces;
    if (!l.acrossPieces) parent[root(parent, l.a)] = root(parent, l.b);
  }
  EXPECT_GT(across, 0u);
  std::set<std::uint32_t> roots;
  for (std::uint32_t i = 0; i < t->size(); ++i) roots.insert(root(parent, i));
  EXPECT_EQ(roots.size(), 4u) << "each piece is one connected set";

  const pbd::GroupDef g = rigidToCluster(*t, movingBody(kBrick, 4.0f));
  ASSERT_EQ(g.distances.size(), t->links.size());
  for (std::size_t l = 0; l < t->links.size(); ++l)
    EXPECT_EQ(g.distances[l].breakStrain, t->links[l].acrossPieces ? 0.04f * 0.5f : 0.5f);
}

// Breaking exactly the links across pieces splits the brick into its 4 pieces: the fragments'
// particle sets are the pieces, each fragment's momenta are its particles' (1e-5 relative, as
// Fragments.SplitInTwoConservesMassAndMomenta), no fragment gains kinetic energy, and each
// fragment's template keeps its particles' pieces (one piece each) so it would crack along them
// again.
TEST(PreFracture, BreakingTheLinksAcrossPiecesGivesThePieces) {
  const auto t =
      buildClusterTemplate(kBrick, {4.0f, bulletLocalInertia(kBrick, 4.0f)}, preFractured(4));
  const Particles p = particlesOf(rigidToCluster(*t, movingBody(kBrick, 4.0f)));
  std::vector<std::uint32_t> broken;
  for (std::uint32_t l = 0; l < t->links.size(); ++l)
    if (t->links[l].acrossPieces) broken.push_back(l);
  const auto frags = splitFragments(*t, p.x, p.v, broken);
  ASSERT_EQ(frags.size(), 4u);
  std::set<std::uint32_t> seen;
  for (const Fragment& f : frags) {
    const std::uint32_t piece = t->pieces[f.particles[0]];
    EXPECT_TRUE(seen.insert(piece).second);
    std::size_t inPiece = 0;
    for (std::uint32_t i = 0; i < t->size(); ++i) inPiece += t->pieces[i] == piece;
    EXPECT_EQ(f.particles.size(), inPiece);
    for (std::uint32_t i : f.particles) EXPECT_EQ(t->pieces[i], piece);
    EXPECT_LE(relErr(f.report.linearMomentumAfter, f.report.linearMomentumBefore), 1e-5);
    EXPECT_LE(relErr(f.report.angularMomentumAfter, f.report.angularMomentumBefore), 1e-5);
    EXPECT_FALSE(f.report.energyGained);
    EXPECT_FALSE(f.debris);
    ASSERT_NE(f.cluster, nullptr);
    ASSERT_EQ(f.cluster->pieces.size(), f.particles.size());
    for (std::uint32_t q : f.cluster->pieces) EXPECT_EQ(q, piece);
    for (const ClusterLink& l : f.cluster->links) EXPECT_FALSE(l.acrossPieces);
  }
}

// The pieces depend on the lattice positions only, not on how the masses meet the inertia: the
// same user seeds on the same brick give the same pieces whether its masses come from the
// quadratic solve (MomentMatchedMasses, the brick's own inertia) or from the positive solve
// (PositiveMasses, an inertia with more spread along x than the quadratic masses reach). The
// test first finds one inertia of each path (asserted, so it cannot pass vacuously).
TEST(PreFracture, SameSeedsGiveTheSamePiecesOnBothMassPaths) {
  ClusterSettings s = preFractured(0);
  s.preFracture.seeds = {Vec3(-0.3f, 0.0f, 0.0f), Vec3(0.1f, 0.1f, 0.0f), Vec3(0.3f, -0.1f, 0.1f)};
  const Vec3 base = bulletLocalInertia(kBrick, 4.0f);
  std::shared_ptr<const ClusterTemplate> quadratic, positive;
  for (float k = 1.0f; k <= 1.6f && !(quadratic && positive); k += 0.05f) {
    // More spread along x: I_y and I_z grow, I_x stays (triangle inequality holds).
    const Vec3 inertia(base.x(), base.y() * k, base.z() * k);
    auto t = buildClusterTemplate(kBrick, {4.0f, inertia}, s);
    if (t->samplingPath == SamplingPath::MomentMatchedMasses && !quadratic) quadratic = t;
    if (t->samplingPath == SamplingPath::PositiveMasses && !positive) positive = t;
  }
  ASSERT_TRUE(quadratic) << "no inertia gave MomentMatchedMasses";
  ASSERT_TRUE(positive) << "no inertia gave PositiveMasses";
  ASSERT_EQ(quadratic->size(), positive->size());
  EXPECT_EQ(quadratic->pieces, positive->pieces);
  EXPECT_NE(quadratic->masses, positive->masses);
  std::set<std::uint32_t> used(quadratic->pieces.begin(), quadratic->pieces.end());
  EXPECT_EQ(used.size(), 3u);
  ASSERT_EQ(quadratic->pieceSeeds.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(quadratic->pieceSeeds[i], s.preFracture.seeds[i]);
}

// The seeds chosen by count are deterministic (two builds: bit-identical pieces and seeds), and
// a count above the particle count gives one piece per particle.
TEST(PreFracture, CountedSeedsAreDeterministic) {
  const MassProperties m{4.0f, bulletLocalInertia(kBrick, 4.0f)};
  const auto a = buildClusterTemplate(kBrick, m, preFractured(5));
  const auto b = buildClusterTemplate(kBrick, m, preFractured(5));
  EXPECT_EQ(a->pieces, b->pieces);
  EXPECT_EQ(a->pieceSeeds, b->pieceSeeds);
  const auto all = buildClusterTemplate(kBrick, m, preFractured(100000));
  std::set<std::uint32_t> used(all->pieces.begin(), all->pieces.end());
  EXPECT_EQ(used.size(), all->size());
}

// Bad pre-fracture and debris settings are refused naming the field and the value.
TEST(PreFracture, BadSettingsThrowNamingTheField) {
  const MassProperties m{4.0f, bulletLocalInertia(kBrick, 4.0f)};
  auto expectError = [&](const ClusterSettings& s, const char* what) {
    try {
      buildClusterTemplate(kBrick, m, s);
      ADD_FAILURE() << "accepted " << what;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  for (float w : {0.0f, -0.5f, 1.5f, std::nanf("")}) {
    ClusterSettings s = preFractured(4);
    s.preFracture.weakening = w;
    expectError(s, "preFracture.weakening");
  }
  ClusterSettings s = preFractured(0);
  s.preFracture.seeds = {Vec3::Zero(), Vec3(std::nanf(""), 0, 0)};
  expectError(s, "preFracture.seeds[1]");
  s = preFractured(4);
  s.model = ClusterModel::ShapeMatching;
  expectError(s, "ShapeMatching");
  s = preFractured(4);
  s.breakable = false;
  expectError(s, "breakable");
  for (float life : {0.0f, -1.0f, std::numeric_limits<float>::infinity()}) {
    s = preFractured(4);
    s.debrisLifetime = life;
    expectError(s, "debrisLifetime");
  }
}

// Debris: with SmallFragments::Debris the pieces under minFragmentParticles are not merged but
// come back flagged as debris (each with exactly its particles' momentum, 1e-5 relative); the
// large pieces are the same particles as without a minimum.
TEST(PreFracture, DebrisPiecesAreKeptApartAndFlagged) {
  ClusterSettings s = preFractured(4);
  s.minFragmentParticles = 4;
  s.smallFragments = SmallFragments::Debris;
  const auto t = buildClusterTemplate(kBrick, {4.0f, bulletLocalInertia(kBrick, 4.0f)}, s);
  const Particles p = particlesOf(rigidToCluster(*t, movingBody(kBrick, 4.0f)));
  // Cut the particle 0 free: every link touching it broken.
  std::vector<std::uint32_t> broken;
  for (std::uint32_t l = 0; l < t->links.size(); ++l)
    if (t->links[l].a == 0 || t->links[l].b == 0) broken.push_back(l);
  const auto frags = splitFragments(*t, p.x, p.v, broken);
  ASSERT_EQ(frags.size(), 2u);
  EXPECT_TRUE(frags[0].debris);
  EXPECT_EQ(frags[0].particles, std::vector<std::uint32_t>{0u});
  EXPECT_FALSE(frags[1].debris);
  EXPECT_EQ(frags[1].particles.size(), t->size() - 1);
  for (const Fragment& f : frags)
    EXPECT_LE(relErr(f.report.linearMomentumAfter, f.report.linearMomentumBefore), 1e-5);
  // Merge mode: the particle joins the rest (one piece).
  auto merged = std::make_shared<ClusterTemplate>(*t);
  merged->settings.smallFragments = SmallFragments::Merge;
  EXPECT_EQ(splitFragments(*merged, p.x, p.v, broken).size(), 1u);
}

}  // namespace
}  // namespace chimera::bridge::test
