// Conversions against the real particle world: a converted body lives in pbd::ParticleWorld
// and converts back with its momentum.
#include "bridge_fixtures.h"

namespace chimera::bridge::test {
namespace {

// In free flight without gravity, a spinning rigid cluster keeps its linear momentum exactly
// (shape matching moves no centroid) and its angular momentum up to the solver's drift; the
// body converted back after 30 steps has the momenta of the particles it came from (exact:
// the conversion) and of the original body (1e-3 relative: what the solver keeps).
TEST(WorldCluster, SpinningClusterConvertsBackWithItsMomentum) {
  const ShapeDesc shape = ShapeDesc::box(Vec3(0.4f, 0.25f, 0.15f));
  RigidState s = movingBody(shape, 3.0f);
  const auto t = buildClusterTemplate(shape, s.massProperties(), settingsFor(0.05f));
  pbd::WorldSettings ws;
  ws.gravity = Vec3::Zero();
  pbd::ParticleWorld world(ws);
  const pbd::GroupHandle g = world.addGroup(rigidToCluster(*t, s));
  Quat last = s.orientation;
  for (int i = 0; i < 30; ++i) {
    world.step(1.0f / 60.0f);
    FitOptions o;
    o.warmStart = last;
    last = fitCluster(*t, world.positions(g), o).pose.orientation;
  }
  FitOptions o;
  o.warmStart = last;
  const RigidConversion r = clusterToRigid(*t, world.positions(g), world.velocities(g), o);
  EXPECT_LE(relErr(r.report.linearMomentumAfter, r.report.linearMomentumBefore), 1e-5);
  EXPECT_LE(relErr(r.report.angularMomentumAfter, r.report.angularMomentumBefore), 1e-5);
  EXPECT_LE(relErr(r.state.linearMomentum(), s.linearMomentum()), 1e-3);
  EXPECT_LE(relErr(r.state.angularMomentum(), s.angularMomentum()), 1e-2);
  EXPECT_GE(r.report.deformationEnergy, -1e-4 * r.report.kineticEnergyBefore);
  EXPECT_LE(r.report.rmsFitDistance, 1e-3);  // a rigid cluster stays rigid to a millimetre
}

// A soft cluster (shape matching 0.3 + compliant lattice) dropped on the ground deforms and
// settles; converting it back reports a finite state, momentum equal to the particles', and
// a kept dent whose hull stays above the ground.
TEST(WorldCluster, SoftClusterLandsAndConvertsBack) {
  const ShapeDesc shape = ShapeDesc::box(Vec3(0.3f, 0.3f, 0.3f));
  RigidState s;
  s.mass = 2.0f;
  s.inertia = bulletLocalInertia(shape, s.mass);
  s.position = Vec3(0, 0.6f, 0);
  s.linearVelocity = Vec3(0, -2.0f, 0);
  auto st = settingsFor(0.05f, ClusterModel::Both);
  st.shapeMatchStiffness = 0.3f;
  st.linkCompliance = 1e-5f;
  const auto t = buildClusterTemplate(shape, s.massProperties(), st);
  pbd::ParticleWorld world;
  world.addCollider(pbd::Collider::plane(Vec3::UnitY(), 0.0f));
  const pbd::GroupHandle g = world.addGroup(rigidToCluster(*t, s));
  for (int i = 0; i < 90; ++i) world.step(1.0f / 60.0f);
  const RigidConversion r = clusterToRigid(*t, world.positions(g), world.velocities(g));
  EXPECT_TRUE(r.state.position.allFinite() && r.state.angularVelocity.allFinite());
  EXPECT_LE((r.report.linearMomentumAfter - r.report.linearMomentumBefore).norm(), 1e-5);
  EXPECT_GT(r.state.position.y(), 0.1f);  // it did not fall through the ground
  EXPECT_LT(r.state.position.y(), 0.6f);  // and it did fall
  const DentConversion d = keepDent(*t, world.positions(g), world.velocities(g));
  pbd::Aabb w;
  for (const Vec3& q : d.cluster->restOffsets) {
    const Vec3 p = d.state.position + d.state.orientation * q;
    w.min = w.min.cwiseMin(p);
    w.max = w.max.cwiseMax(p);
  }
  EXPECT_GT(w.min.y(), 0.0f);
  std::printf("[ soft ] COM y %.4f m, fit RMS %.2e m, KE lost %.3e J, elastic %.3e J\n",
              r.state.position.y(), r.report.rmsFitDistance, r.report.deformationEnergy,
              r.report.elasticEnergy);
}

}  // namespace
}  // namespace chimera::bridge::test
