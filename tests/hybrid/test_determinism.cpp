// Determinism: a scene with switches, coupling and fractures run twice gives an identical
// state hash at every step.
#include "hybrid_fixtures.h"

namespace chimera::test {
namespace {

std::vector<std::uint64_t> runScene() {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  std::vector<BodyId> ids;
  for (int i = 0; i < 12; ++i) {
    BodyDef d = boxDef(Vec3::Constant(0.2f), 1.0f,
                       Vec3(0.5f * float(i % 3), 0.3f + 0.5f * float(i), 0.1f * float(i % 2)));
    d.policies.impact = {true, 2.0f};
    d.policies.rest.enabled = true;
    ids.push_back(w.createBody(d));
  }
  BodyDef b = boxDef(Vec3(0.3f, 0.3f, 0.1f), 2.0f, Vec3(3, 0.35f, 0), Representation::Particles);
  b.cluster.model = bridge::ClusterModel::DistanceNetwork;
  b.cluster.breakable = true;
  b.cluster.breakStrain = 0.02f;
  b.policies.fracture.enabled = true;
  w.createBody(b);
  BodyDef p = boxDef(Vec3::Constant(0.1f), 2.0f, Vec3(3, 0.4f, -2));
  p.shape = bridge::ShapeDesc::sphere(0.1f);
  p.linearVelocity = Vec3(0, 1.0f, 25.0f);
  w.createBody(p);
  std::vector<std::uint64_t> hashes;
  int fractures = 0, switches = 0;
  for (int step = 0; step < 150; ++step) {
    if (step % 20 == 5)
      w.requestSwitch(ids[std::size_t(step / 20) % ids.size()], Representation::Particles);
    const HybridStepReport& r = w.step();
    fractures += int(r.fractures.size());
    switches += int(r.switches.size());
    hashes.push_back(w.stateHash());
  }
  EXPECT_GT(fractures, 0);
  EXPECT_GT(switches, 4);
  return hashes;
}

TEST(Determinism, SceneWithSwitchesAndFracturesGivesIdenticalHashesEveryStep) {
  const std::vector<std::uint64_t> a = runScene();
  const std::vector<std::uint64_t> b = runScene();
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i], b[i]) << "step " << i;
}

}  // namespace
}  // namespace chimera::test
