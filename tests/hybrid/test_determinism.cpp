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

// Threads (src/README.md, "Threads"): a pile of 48 particle boxes (125 particles each) on 12
// rigid ones, with switches both ways, stepped with 1, 2 and 8 particle threads
// (HybridSettings::particles.threads) and with a job system set through HybridWorld: the same
// state hash at every step. Exact equality: no tolerance.
struct ReverseJobs final : pbd::JobSystem {
  std::uint32_t calls = 0;
  void run(std::uint32_t count, pbd::ChunkTask task) override {
    ++calls;
    for (std::uint32_t c = count; c-- > 0;) task(c);  // reverse: any order must do
  }
};

std::vector<std::uint64_t> runPile(int threads, pbd::JobSystem* jobs = nullptr) {
  HybridSettings settings;
  settings.particles.threads = threads;
  HybridWorld w(settings);
  if (jobs) w.setJobSystem(jobs);
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  std::vector<BodyId> ids;
  for (int i = 0; i < 60; ++i) {
    const Representation rep = i < 12 ? Representation::Rigid : Representation::Particles;
    const Vec3 at(0.45f * float(i % 4), 0.2f + 0.45f * float(i / 4 % 3) + 1.4f * float(i / 12),
                  0.45f * float(i / 4 % 2));
    ids.push_back(w.createBody(boxDef(Vec3::Constant(0.2f), 1.0f, at, rep)));
  }
  std::vector<std::uint64_t> hashes;
  for (int step = 0; step < 60; ++step) {
    if (step % 10 == 3)
      w.requestSwitch(ids[std::size_t(step)],
                      step % 20 == 3 ? Representation::Rigid : Representation::Particles);
    w.step();
    hashes.push_back(w.stateHash());
  }
  return hashes;
}

TEST(Determinism, PileIsBitIdenticalFor1_2And8ParticleThreadsAndAJobSystem) {
  const std::vector<std::uint64_t> one = runPile(1);
  for (int threads : {2, 8}) {
    const std::vector<std::uint64_t> many = runPile(threads);
    for (std::size_t i = 0; i < one.size(); ++i)
      ASSERT_EQ(one[i], many[i]) << threads << " threads, step " << i;
  }
  ReverseJobs jobs;
  const std::vector<std::uint64_t> hooked = runPile(1, &jobs);
  for (std::size_t i = 0; i < one.size(); ++i) ASSERT_EQ(one[i], hooked[i]) << "step " << i;
  EXPECT_GT(jobs.calls, 0u);  // the pile's loops did run through it
  EXPECT_NE(one.front(), one.back());
}

}  // namespace
}  // namespace chimera::test
