// Rigid <-> cluster conversions: round trips, energy bookkeeping, dents, per-frame pose.
#include "bridge_fixtures.h"

namespace chimera::bridge::test {
namespace {

struct RoundTripErrors {
  double mass = 0, com = 0, momentum = 0, angularMomentum = 0, angle = 0, energyGain = 0;
  void max(const RoundTripErrors& o) {
    mass = std::max(mass, o.mass);
    com = std::max(com, o.com);
    momentum = std::max(momentum, o.momentum);
    angularMomentum = std::max(angularMomentum, o.angularMomentum);
    angle = std::max(angle, o.angle);
    energyGain = std::max(energyGain, o.energyGain);
  }
};

// rigid -> cluster -> rigid, with the rotation extraction started from the identity (the hard
// case: the true rotation can be anywhere on SO(3)).
RoundTripErrors roundTrip(const ClusterTemplate& t, const RigidState& s) {
  const pbd::GroupDef g = rigidToCluster(t, s);
  const Particles p = particlesOf(g);
  FitOptions o;
  o.warmStart = Quat::Identity();
  o.maxIterations = 200;
  const RigidConversion back = clusterToRigid(t, p.x, p.v, o);
  RoundTripErrors e;
  e.mass = relErr(double(back.state.mass), double(s.mass));
  e.com = (back.state.position - s.position).norm();
  // Relative to |P| (or to M * 1 mm/s for a body at rest, so rounding is not divided by ~0).
  e.momentum = (back.state.linearMomentum() - s.linearMomentum()).norm() /
               std::max(s.linearMomentum().norm(), 1e-3 * s.mass);
  const double lScale = std::max(s.angularMomentum().norm(), 1e-3 * s.inertia.maxCoeff());
  e.angularMomentum = (back.state.angularMomentum() - s.angularMomentum()).norm() / lScale;
  e.angle = back.state.orientation.angularDistance(s.orientation);
  e.energyGain = (back.state.kineticEnergy() - s.kineticEnergy()) / s.kineticEnergy();
  return e;
}

void expectWithinIssueBounds(const RoundTripErrors& e) {
  EXPECT_LE(e.mass, 1e-6);             // float masses M/N, summed in double
  EXPECT_LE(e.com, 1e-5);              // m; float positions ~10 m from the origin round at 1e-6
  EXPECT_LE(e.momentum, 1e-5);         // relative
  EXPECT_LE(e.angularMomentum, 1e-4);  // relative; omega = I^-1 L is exact up to rounding
  EXPECT_LE(e.angle, 1e-4);            // rad; robust extraction converges to float precision
  EXPECT_LE(e.energyGain, 1e-4);       // kinetic energy never higher after (relative)
}

TEST(RoundTrip, EveryShapeType) {
  RoundTripErrors worst;
  for (const auto& [name, shape] : everyShape()) {
    SCOPED_TRACE(name);
    const RigidState s = movingBody(shape, 4.0f);
    const auto t = buildClusterTemplate(shape, s.massProperties(), settingsFor(0.04f));
    const RoundTripErrors e = roundTrip(*t, s);
    expectWithinIssueBounds(e);
    worst.max(e);
  }
  std::printf(
      "[ every shape ] max errors: mass %.2e com %.2e m P %.2e L %.2e angle %.2e rad "
      "KE gain %.2e\n",
      worst.mass, worst.com, worst.momentum, worst.angularMomentum, worst.angle, worst.energyGain);
}

// 50 seeded random shapes (every convex type and compounds), masses 0.1..100 kg (log-uniform),
// poses within 10 m of the origin, any orientation, speeds up to 5 m/s and 5 rad/s per axis.
TEST(RoundTrip, FiftySeededRandomBodies) {
  Rng rng(20240917u);
  RoundTripErrors worst;
  for (int c = 0; c < 50; ++c) {
    SCOPED_TRACE(c);
    const double size = rng.uniform(0.2, 1.0);
    auto dim = [&] { return float(size * rng.uniform(0.3, 1.0)); };
    ShapeDesc shape;
    switch (rng.below(7)) {
      case 0:
        shape = ShapeDesc::box(Vec3(dim(), dim(), dim()));
        break;
      case 1:
        shape = ShapeDesc::sphere(dim());
        break;
      case 2:
        shape = ShapeDesc::capsule(dim() * 0.5f, dim(), int(rng.below(3)));
        break;
      case 3:
        shape = ShapeDesc::cylinder(dim(), dim(), int(rng.below(3)));
        break;
      case 4:
        shape = ShapeDesc::cone(dim(), dim(), int(rng.below(3)));
        break;
      case 5: {
        std::vector<Vec3> pts;
        for (int k = 0; k < 12; ++k) pts.push_back(rng.vec(-size, size));
        shape = ShapeDesc::convexHull(pts, 0.02f);
        break;
      }
      default: {
        std::vector<ShapeChild> ch;
        ch.push_back({Pose{rng.vec(-0.2 * size, 0.2 * size), rng.rotation()},
                      ShapeDesc::box(Vec3(dim(), dim(), dim()))});
        ch.push_back({Pose{rng.vec(-0.5 * size, 0.5 * size), Quat::Identity()},
                      ShapeDesc::sphere(dim() * 0.6f)});
        shape = ShapeDesc::compound(std::move(ch));
      }
    }
    RigidState s;
    s.mass = float(std::exp(rng.uniform(std::log(0.1), std::log(100.0))));
    s.inertia = bulletLocalInertia(shape, s.mass);
    s.position = rng.vec(-10, 10);
    s.orientation = rng.rotation();
    s.linearVelocity = rng.vec(-5, 5);
    s.angularVelocity = rng.vec(-5, 5);
    const pbd::Aabb b = coreBounds(shape);
    const float radius = 0.5f * (b.max - b.min).maxCoeff() / 8.0f;
    const auto t = buildClusterTemplate(shape, s.massProperties(), settingsFor(radius));
    const RoundTripErrors e = roundTrip(*t, s);
    expectWithinIssueBounds(e);
    worst.max(e);
  }
  std::printf(
      "[ 50 random  ] max errors: mass %.2e com %.2e m P %.2e L %.2e angle %.2e rad "
      "KE gain %.2e\n",
      worst.mass, worst.com, worst.momentum, worst.angularMomentum, worst.angle, worst.energyGain);
}

// The particles of a rigid body carry its momentum, angular momentum and kinetic energy
// (report, double sums of float particles: <= 1e-5 relative).
TEST(RigidToCluster, ConservesMomentumAndEnergy) {
  const ShapeDesc shape = threePartCompound();
  const RigidState s = movingBody(shape, 7.0f);
  const auto t =
      buildClusterTemplate(shape, s.massProperties(), settingsFor(0.04f, ClusterModel::Both));
  ConversionReport r;
  const pbd::GroupDef g = rigidToCluster(*t, s, &r);
  EXPECT_EQ(g.particles.size(), t->size());
  EXPECT_EQ(g.shapeMatches.size(), 1u);
  EXPECT_EQ(g.distances.size(), t->links.size());
  EXPECT_LE(relErr(r.linearMomentumAfter, r.linearMomentumBefore), 1e-5);
  EXPECT_LE(relErr(r.angularMomentumAfter, r.angularMomentumBefore), 1e-5);
  EXPECT_LE(std::fabs(r.deformationEnergy) / r.kineticEnergyBefore, 1e-5);
}

// cluster -> rigid -> cluster for a rigidly moving cluster gives back the same particles
// (<= 1e-5 m) and velocities (<= 1e-5 m/s + 1e-5 relative): positions ~3 m from the origin
// round at ~3e-7 m in float.
TEST(RoundTrip, ClusterRigidClusterGivesTheSameParticles) {
  for (const auto& [name, shape] : everyShape()) {
    SCOPED_TRACE(name);
    const RigidState s = movingBody(shape, 2.0f);
    const auto t = buildClusterTemplate(shape, s.massProperties(), settingsFor(0.05f));
    const Particles p0 = particlesOf(rigidToCluster(*t, s));
    FitOptions o;
    o.warmStart = s.orientation;  // warm start as a live cluster would have it
    const RigidConversion r = clusterToRigid(*t, p0.x, p0.v, o);
    const Particles p1 = particlesOf(rigidToCluster(*t, r.state));
    double dx = 0, dv = 0;
    for (std::size_t i = 0; i < t->size(); ++i) {
      dx = std::max(dx, double((p1.x[i] - p0.x[i]).norm()));
      dv = std::max(dv, double((p1.v[i] - p0.v[i]).norm()) / (1.0 + p0.v[i].norm()));
    }
    EXPECT_LE(dx, 1e-5);
    EXPECT_LE(dv, 1e-5);
    EXPECT_LE(r.report.fitResidual, 1e-10 * s.mass);
  }
}

// A cluster at rest whose particles vibrate radially (v_i = k r_i) has no momentum and no
// angular momentum (sum m r = 0, r x r = 0): the rigid body is at rest and all the kinetic
// energy, by hand 1/2 k^2 sum m |r|^2 = 1/2 k^2 (Ix + Iy + Iz) / 2, is deformation energy.
TEST(ClusterToRigid, VibrationEnergyIsReportedAsDeformation) {
  const ShapeDesc box = ShapeDesc::box(Vec3(0.4f, 0.3f, 0.2f));
  const MassProperties mp{3.0f, bulletLocalInertia(box, 3.0f)};
  const auto t = buildClusterTemplate(box, mp, settingsFor(0.05f));
  const float k = 2.0f;  // 1/s
  std::vector<Vec3> x, v;
  for (const Vec3& r : t->restOffsets) {
    x.push_back(Vec3(5, 1, 0) + r);
    v.push_back(k * r);
  }
  const RigidConversion c = clusterToRigid(*t, x, v);
  const double hand = 0.5 * k * k * mp.inertia.cast<double>().sum() / 2.0;
  EXPECT_NEAR(c.report.kineticEnergyBefore, hand, 1e-6 * hand);
  EXPECT_NEAR(c.report.deformationEnergy, hand, 1e-5 * hand);  // rigid KE ~ rounding only
  EXPECT_LE(c.state.linearVelocity.norm(), 1e-6f);
  EXPECT_LE(c.state.angularVelocity.norm(), 1e-5f);
  EXPECT_FALSE(c.report.energyGained);
}

// A cluster spinning about a principal axis while expanded by a factor 2 carries
// L = 4 I_b omega0; snapping back to the rest inertia I_b gives omega = 4 omega0 and a kinetic
// energy 4 times higher: by hand, deformationEnergy = KE - 4 KE = -3 KE, and it is flagged.
// Momentum stays exact (1e-5 relative). The same expanded cluster kept as a dent has the
// particles' inertia, so its kinetic energy equals the particles' (1e-5 relative).
TEST(ClusterToRigid, EnergyFromAnExpandedClusterIsReportedAndFlagged) {
  const ShapeDesc box = ShapeDesc::box(Vec3(0.3f, 0.3f, 0.3f));
  const MassProperties mp{2.0f, bulletLocalInertia(box, 2.0f)};
  const auto t = buildClusterTemplate(box, mp, settingsFor(0.05f));
  const Vec3 w0(0.0f, 1.5f, 0.0f);
  std::vector<Vec3> x, v;
  for (const Vec3& r : t->restOffsets) {
    x.push_back(2.0f * r);
    v.push_back(w0.cross(2.0f * r));
  }
  const RigidConversion c = clusterToRigid(*t, x, v);
  const double ke = c.report.kineticEnergyBefore;
  EXPECT_NEAR(ke, 0.5 * 4.0 * mp.inertia.y() * w0.squaredNorm(), 1e-5 * ke);
  EXPECT_NEAR(c.report.deformationEnergy, -3.0 * ke, 1e-4 * ke);
  EXPECT_TRUE(c.report.energyGained);
  EXPECT_NEAR(c.state.angularVelocity.y(), 4.0f * w0.y(), 1e-4f);
  EXPECT_LE(relErr(c.report.angularMomentumAfter, c.report.angularMomentumBefore), 1e-5);
  const DentConversion d = keepDent(*t, x, v);
  EXPECT_NEAR(d.report.deformationEnergy, 0.0, 1e-5 * ke);
  EXPECT_FALSE(d.report.energyGained);
}

// Stretched compliant links release strain energy 1/2 (dL)^2 / alpha per link on snap-back
// (hand computation for a uniform stretch by 1%).
TEST(ClusterToRigid, ElasticEnergyOfCompliantLinks) {
  const ShapeDesc cube = ShapeDesc::box(Vec3::Constant(0.15f));
  auto st = settingsFor(0.05f, ClusterModel::DistanceNetwork);
  st.linkCompliance = 1e-4f;
  const auto t = buildClusterTemplate(cube, {1.0f, bulletLocalInertia(cube, 1.0f)}, st);
  std::vector<Vec3> x, v(t->size(), Vec3::Zero());
  for (const Vec3& r : t->restOffsets) x.push_back(1.01f * r);
  double hand = 0;
  for (const auto& l : t->links) hand += 0.5 * std::pow(0.01 * l.restLength, 2) / 1e-4;
  const RigidConversion c = clusterToRigid(*t, x, v);
  EXPECT_NEAR(c.report.elasticEnergy, hand, 1e-3 * hand);  // float lengths: 1e-7 of 1e-2
  EXPECT_GT(c.report.fitResidual, 0.0);
}

// Keeping a dent: compress a box cluster to 80% along y and stretch it to 110% along x; the new
// hull's bounds are the deformed particle bounds plus the margin (the particle radius), to
// float rounding (1e-5 m), and momentum is exact (1e-5 relative).
TEST(KeepDent, ChangesTheShapeBoundsAsExpected) {
  const ShapeDesc box = ShapeDesc::box(Vec3(0.5f, 0.4f, 0.3f));
  const MassProperties mp{5.0f, bulletLocalInertia(box, 5.0f)};
  const auto t = buildClusterTemplate(box, mp, settingsFor(0.05f, ClusterModel::Both));
  const Vec3 scale(1.1f, 0.8f, 1.0f);
  const Vec3 c(0.0f, 3.0f, 0.0f), vel(1.0f, 0.0f, 0.0f), w(0.0f, 0.0f, 0.5f);
  std::vector<Vec3> x, v;
  pbd::Aabb rest;
  for (const Vec3& r : t->restOffsets) {
    x.push_back(c + r.cwiseProduct(scale));
    v.push_back(vel + w.cross(r.cwiseProduct(scale)));
    rest.min = rest.min.cwiseMin(r);
    rest.max = rest.max.cwiseMax(r);
  }
  const DentConversion d = keepDent(*t, x, v);
  ASSERT_EQ(d.cluster->shape.type, ShapeType::ConvexHull);
  EXPECT_FLOAT_EQ(d.cluster->shape.margin, 0.05f);
  // In the new body frame the hull's extents are the deformed extents (axes possibly permuted).
  const pbd::Aabb nb = localBounds(d.cluster->shape);
  std::array<float, 3> got{}, want{};
  for (int k = 0; k < 3; ++k) {
    got[k] = nb.max[k] - nb.min[k];
    want[k] = (rest.max[k] - rest.min[k]) * scale[k] + 2 * 0.05f;
  }
  std::sort(got.begin(), got.end());
  std::sort(want.begin(), want.end());
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], want[k], 1e-5f);
  // The hull points placed by the new pose are the deformed particles, so in the world the
  // body's y extent shrank to 80% and its x extent grew to 110%.
  pbd::Aabb world;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const Vec3 p = d.state.position + d.state.orientation * d.cluster->restOffsets[i];
    EXPECT_LE((p - x[i]).norm(), 1e-5f);
    world.min = world.min.cwiseMin(p);
    world.max = world.max.cwiseMax(p);
  }
  EXPECT_NEAR(world.max.y() - world.min.y(), 0.8f * (rest.max.y() - rest.min.y()), 1e-5f);
  EXPECT_NEAR(world.max.x() - world.min.x(), 1.1f * (rest.max.x() - rest.min.x()), 1e-5f);
  EXPECT_LE(relErr(d.report.linearMomentumAfter, d.report.linearMomentumBefore), 1e-5);
  EXPECT_LE(relErr(d.report.angularMomentumAfter, d.report.angularMomentumBefore), 1e-5);
  EXPECT_LE(d.report.kineticEnergyAfter, d.report.kineticEnergyBefore * (1 + 1e-6));
  // The new template reproduces its own inertia (1e-5 relative) and round trips.
  EXPECT_LE(relErr(particleInertia(*d.cluster),
                   Eigen::Matrix3d(d.state.inertia.cast<double>().asDiagonal())),
            1e-5);
  EXPECT_EQ(d.cluster->links.size(), t->links.size());
}

// The per-frame body transform of a live cluster equals the pose it was placed with (1e-5 m,
// 1e-5 rad) and, warm-started from the last frame, needs fewer iterations than a cold start
// (the extraction converges linearly, so the count grows with the distance to travel).
TEST(FitCluster, GivesTheBodyTransformWithoutConverting) {
  const ShapeDesc shape = ShapeDesc::cylinder(0.3f, 0.5f);
  RigidState s = movingBody(shape, 1.0f);
  const auto t = buildClusterTemplate(shape, s.massProperties(), settingsFor(0.05f));
  Quat last = s.orientation;
  for (int frame = 0; frame < 10; ++frame) {
    s.orientation = (Quat(Eigen::AngleAxisf(0.05f, Vec3(0, 1, 0))) * s.orientation).normalized();
    const Particles p = particlesOf(rigidToCluster(*t, s));
    FitOptions o;
    o.warmStart = last;
    const ClusterFit f = fitCluster(*t, p.x, o);
    EXPECT_LE((f.pose.position - s.position).norm(), 1e-5f);
    EXPECT_LE(f.pose.orientation.angularDistance(s.orientation), 1e-5f);
    FitOptions cold;
    cold.maxIterations = 500;
    const ClusterFit c = fitCluster(*t, p.x, cold);
    EXPECT_LT(f.iterations, c.iterations);
    EXPECT_LE(c.pose.orientation.angularDistance(s.orientation), 1e-5f);
    if (frame == 9)
      std::printf("[ fit ] iterations warm %d, cold %d\n", f.iterations, c.iterations);
    last = f.pose.orientation;
  }
}

}  // namespace
}  // namespace chimera::bridge::test
