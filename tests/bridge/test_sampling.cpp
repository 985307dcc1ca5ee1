// Sampling a shape into particles whose mass, centre of mass and inertia are the body's.
#include "bridge_fixtures.h"

#include <set>

namespace chimera::bridge::test {
namespace {

// Every shape: sum m_i = M (<= 1e-6 relative: float masses M/N summed in double), sum m_i r_i
// = 0 (<= 1e-6 m: float rounding of offsets of ~0.5 m), and the full point-inertia tensor
// equals diag(Bullet's inertia) (<= 1e-5 relative, the bound; the map is exact in
// double, what remains is float rounding of the offsets, ~1e-7).
TEST(Sampling, MassCentreAndFullInertiaMatchTheBodyForEveryShape) {
  for (const auto& [name, shape] : everyShape()) {
    SCOPED_TRACE(name);
    const MassProperties mp{2.5f, bulletLocalInertia(shape, 2.5f)};
    const auto t = buildClusterTemplate(shape, mp, settingsFor(0.04f));
    ASSERT_GE(t->size(), 8u);
    double m = 0;
    Vec3d mr = Vec3d::Zero();
    for (std::size_t i = 0; i < t->size(); ++i) {
      m += t->masses[i];
      mr += double(t->masses[i]) * t->restOffsets[i].cast<double>();
    }
    EXPECT_LE(relErr(m, 2.5), 1e-6);
    EXPECT_LE(mr.norm() / m, 1e-6);
    const Eigen::Matrix3d target = mp.inertia.cast<double>().asDiagonal();
    EXPECT_LE(relErr(particleInertia(*t), target), 1e-5) << particleInertia(*t);
  }
}

// The sample fills the shape and stays inside it: the lattice nodes of a box run from r to
// h - r, and moment-matched masses (not a map) give the solid box's inertia, so positions are
// untouched (inertiaMap = identity) and every particle sphere is inside the box (<= 1e-6 m:
// float rounding of offsets of ~0.5 m is ~3e-8 m).
TEST(Sampling, BoxSampleStaysInsideTheBox) {
  const ShapeDesc box = ShapeDesc::box(Vec3(0.5f, 0.5f, 0.5f));
  const auto t =
      buildClusterTemplate(box, {1.0f, bulletLocalInertia(box, 1.0f)}, settingsFor(0.05f));
  EXPECT_EQ(t->size(), 1000u);
  EXPECT_EQ(t->samplingPath, SamplingPath::MomentMatchedMasses);
  EXPECT_EQ(t->inertiaMap, Mat3::Identity());
  EXPECT_EQ(t->samplingShift, Vec3::Zero());
  EXPECT_EQ(t->surfaceOvershoot, 0.0f);
  for (const Vec3& r : t->restOffsets) EXPECT_LE(r.cwiseAbs().maxCoeff() + 0.05f, 0.5f + 1e-6f);
}

// A box thinner than a particle still gets at least two layers across its thickness, so its
// second moment is not singular and its inertia can be matched (<= 1e-5 relative).
TEST(Sampling, ThinBoxGetsTwoLayers) {
  const ShapeDesc thin = ShapeDesc::box(Vec3(0.5f, 0.005f, 0.3f));
  const MassProperties mp{1.0f, bulletLocalInertia(thin, 1.0f)};
  const auto t = buildClusterTemplate(thin, mp, settingsFor(0.05f));
  std::set<float> ys;
  for (const Vec3& r : t->restOffsets) ys.insert(r.y());
  EXPECT_GE(ys.size(), 2u);
  EXPECT_LE(relErr(particleInertia(*t), Eigen::Matrix3d(mp.inertia.cast<double>().asDiagonal())),
            1e-5);
}

// The same input gives bit-identical templates (determinism of the sampling).
TEST(Sampling, Deterministic) {
  const ShapeDesc s = threePartCompound();
  const MassProperties mp{3.0f, bulletLocalInertia(s, 3.0f)};
  const auto a = buildClusterTemplate(s, mp, settingsFor(0.05f, ClusterModel::Both));
  const auto b = buildClusterTemplate(s, mp, settingsFor(0.05f, ClusterModel::Both));
  ASSERT_EQ(a->size(), b->size());
  ASSERT_EQ(a->links.size(), b->links.size());
  for (std::size_t i = 0; i < a->size(); ++i) EXPECT_EQ(a->restOffsets[i], b->restOffsets[i]);
  for (std::size_t i = 0; i < a->links.size(); ++i) {
    EXPECT_EQ(a->links[i].a, b->links[i].a);
    EXPECT_EQ(a->links[i].restLength, b->links[i].restLength);
  }
}

// Lattice links of an n^3 block: 3 n^2 (n-1) face links, 6 n (n-1)^2 edge diagonals and
// 4 (n-1)^3 body diagonals (n = 3: 54 + 72 + 32 = 158); rest lengths are the mapped distances.
TEST(Sampling, DistanceNetworkHasNeighboursAndDiagonals) {
  const ShapeDesc cube = ShapeDesc::box(Vec3::Constant(0.15f));
  const MassProperties mp{1.0f, bulletLocalInertia(cube, 1.0f)};
  auto st = settingsFor(0.05f, ClusterModel::DistanceNetwork);
  const auto t = buildClusterTemplate(cube, mp, st);
  ASSERT_EQ(t->size(), 27u);
  EXPECT_EQ(t->links.size(), 158u);
  for (const auto& l : t->links)
    EXPECT_FLOAT_EQ(l.restLength, (t->restOffsets[l.a] - t->restOffsets[l.b]).norm());
  st.diagonalLinks = false;
  EXPECT_EQ(buildClusterTemplate(cube, mp, st)->links.size(), 54u);
  // Shape matching alone carries no links.
  EXPECT_TRUE(buildClusterTemplate(cube, mp, settingsFor(0.05f))->links.empty());
}

// A compound's centre of mass is its origin (Bullet's convention) even though its volume is
// not centred there. Its Bullet inertia (the box of its children's bounds) needs more spread
// than points inside it have, so the sample is blended towards the inertia map, and the affine
// map recorded in the template reproduces the rest offsets from the lattice.
TEST(Sampling, CompoundReportsTheMapToItsCentreOfMass) {
  const ShapeDesc s = threePartCompound();
  const auto t = buildClusterTemplate(s, {1.0f, bulletLocalInertia(s, 1.0f)}, settingsFor(0.04f));
  // The masses, not a shift, put the centre of mass on the origin: the unweighted centroid of
  // the offsets, (1 - b) x the lattice's, stays off it (the lattice centroid is ~0.1 m away).
  Vec3d plain = Vec3d::Zero(), weighted = Vec3d::Zero();
  for (std::size_t i = 0; i < t->size(); ++i) {
    plain += t->restOffsets[i].cast<double>() / double(t->size());
    weighted += double(t->masses[i]) * t->restOffsets[i].cast<double>();
  }
  EXPECT_LT(t->mapBlend, 1.0f);
  EXPECT_GT(plain.norm(), 0.01);
  EXPECT_LE(weighted.norm(), 1e-6);
  // r_i = inertiaMap p_i + samplingShift: the shift is -b T p_mean, zero on the mass paths.
  if (t->samplingPath == SamplingPath::BlendedMap)
    EXPECT_GT(t->samplingShift.norm(), 0.0f);
  else
    EXPECT_EQ(t->samplingShift, Vec3::Zero());
}

// A hull of many points (as keepDent and fragments make: one point per particle) samples from
// the extreme points of 98 directions and still matches its inertia (1e-5 relative) and fills
// most of its volume (the sampled subset hull is inside the true hull).
TEST(Sampling, HullOfManyPoints) {
  Rng rng(11);
  std::vector<Vec3> pts;
  for (int i = 0; i < 400; ++i) {
    Vec3 d = rng.vec(-1, 1);
    if (d.norm() < 1e-3f) continue;
    pts.push_back(d.normalized().cwiseProduct(Vec3(0.5f, 0.3f, 0.4f)) *
                  float(rng.uniform(0.9, 1.0)));
  }
  const ShapeDesc hull = ShapeDesc::convexHull(pts, 0.02f);
  const MassProperties mp{2.0f, bulletLocalInertia(hull, 2.0f)};
  const auto t = buildClusterTemplate(hull, mp, settingsFor(0.04f));
  // Ellipsoid volume 4/3 pi abc ~ 0.25 m^3, lattice cell 0.08^3: ~490 cells inside.
  EXPECT_GT(t->size(), 300u);
  EXPECT_LE(relErr(particleInertia(*t), Eigen::Matrix3d(mp.inertia.cast<double>().asDiagonal())),
            1e-5);
}

}  // namespace
}  // namespace chimera::bridge::test
