// HybridWorld benchmarks: the cost of the hybrid layer on an all-rigid pile against plain
// Bullet (BM_BulletPlain vs BM_HybridAllRigid, target ratio <= 1.05), the same pile with 100
// clusters (BM_HybridMixed), and the cost of switching (BM_SwitchStorm). Every run steps a
// fresh scene the same fixed number of steps, so the runs compare the same physics.

#include <benchmark/benchmark.h>
#include <btBulletDynamicsCommon.h>
#include <chimera/hybrid/hybrid.h>

#include <memory>
#include <vector>

namespace chimera::bench {
namespace {

constexpr float kHalf = 0.25f;
constexpr int kSteps = 240;      // 4 s at 60 Hz: falling, impact, pile
constexpr int kMixedSteps = 30;  // the particle step dominates: a shorter run of the same pile

// Box i of the pile: a 10 x N x 10 lattice, spacing 0.6 m, a little rotated.
Pose pileSlot(int i) {
  const int x = i % 10, z = (i / 10) % 10, y = i / 100;
  return {Vec3(0.6f * float(x) - 2.7f, 0.5f + 0.6f * float(y), 0.6f * float(z) - 2.7f),
          Quat(Eigen::AngleAxisf(0.1f * float(i % 7), Vec3(1, 2, 3).normalized()))};
}

struct PlainPile {
  btDefaultCollisionConfiguration config;
  std::unique_ptr<btCollisionDispatcher> dispatcher;
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  std::unique_ptr<btDiscreteDynamicsWorld> world;
  btStaticPlaneShape ground{btVector3(0, 1, 0), 0.0f};
  btBoxShape box{btVector3(kHalf, kHalf, kHalf)};
  std::vector<std::unique_ptr<btRigidBody>> bodies;
  explicit PlainPile(int n) {
    config.setPlaneConvexMultipointIterations(3, 3);  // as HybridSettings' default
    dispatcher = std::make_unique<btCollisionDispatcher>(&config);
    world =
        std::make_unique<btDiscreteDynamicsWorld>(dispatcher.get(), &broadphase, &solver, &config);
    world->setGravity(btVector3(0, -9.81f, 0));
    world->getSolverInfo().m_numIterations = 10;
    btRigidBody::btRigidBodyConstructionInfo g(0.0f, nullptr, &ground);
    bodies.push_back(std::make_unique<btRigidBody>(g));
    world->addRigidBody(bodies.back().get());
    btVector3 inertia;
    box.setMargin(0.025f);
    box.calculateLocalInertia(1.0f, inertia);
    for (int i = 0; i < n; ++i) {
      const Pose p = pileSlot(i);
      btRigidBody::btRigidBodyConstructionInfo info(1.0f, nullptr, &box, inertia);
      info.m_startWorldTransform = btTransform(
          btQuaternion(p.orientation.x(), p.orientation.y(), p.orientation.z(), p.orientation.w()),
          btVector3(p.position.x(), p.position.y(), p.position.z()));
      bodies.push_back(std::make_unique<btRigidBody>(info));
      world->addRigidBody(bodies.back().get());
    }
  }
  ~PlainPile() {
    for (std::size_t i = bodies.size(); i-- > 0;) world->removeRigidBody(bodies[i].get());
  }
};

std::unique_ptr<HybridWorld> hybridPile(int n, int clusters, std::vector<BodyId>* ids = nullptr) {
  auto w = std::make_unique<HybridWorld>();
  w->addStaticPlane(Vec3::UnitY(), 0.0f);
  BodyDef d;
  d.shape = bridge::ShapeDesc::box(Vec3::Constant(kHalf));
  d.mass = 1.0f;
  for (int i = 0; i < n; ++i) {
    d.pose = pileSlot(i);
    // Every (n / clusters)-th box is a cluster, spread through the pile.
    d.representation =
        clusters > 0 && i % (n / clusters) == 0 ? Representation::Particles : Representation::Rigid;
    const BodyId id = w->createBody(d);
    if (ids) ids->push_back(id);
  }
  return w;
}

void BM_BulletPlain(benchmark::State& state) {
  for (auto _ : state) {
    state.PauseTiming();
    auto pile = std::make_unique<PlainPile>(int(state.range(0)));
    state.ResumeTiming();
    for (int s = 0; s < kSteps; ++s) pile->world->stepSimulation(1.0f / 60.0f, 0);
    state.PauseTiming();
    pile.reset();
    state.ResumeTiming();
  }
  state.counters["ms_per_step"] =
      benchmark::Counter(double(state.iterations()) * kSteps,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_HybridAllRigid(benchmark::State& state) {
  for (auto _ : state) {
    state.PauseTiming();
    auto w = hybridPile(int(state.range(0)), 0);
    state.ResumeTiming();
    for (int s = 0; s < kSteps; ++s) w->step();
    state.PauseTiming();
    w.reset();
    state.ResumeTiming();
  }
  state.counters["ms_per_step"] =
      benchmark::Counter(double(state.iterations()) * kSteps,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_HybridMixed(benchmark::State& state) {
  double gather = 0.0, particles = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    auto w = hybridPile(int(state.range(0)), 100);
    state.ResumeTiming();
    for (int s = 0; s < kMixedSteps; ++s) {
      const StepProfile& p = w->step().profile;
      gather += p.gather;
      particles += p.particleStep;
    }
    state.PauseTiming();
    w.reset();
    state.ResumeTiming();
  }
  const double steps = double(state.iterations()) * kMixedSteps;
  state.counters["ms_per_step"] =
      benchmark::Counter(steps, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["gather_ms"] = gather / steps;
  state.counters["particle_ms"] = particles / steps;
}

// 100 switches a step in a 1000-body pile: bodies k, k+10, ... alternate representation. The
// first 10 rounds turn every body into particles (125 each), the next 10 turn them back, so the
// removals of groups come from a world of up to 125,000 particles.
void BM_SwitchStorm(benchmark::State& state) {
  std::vector<BodyId> ids;
  auto w = hybridPile(int(state.range(0)), 0, &ids);
  for (int s = 0; s < 60; ++s) w->step();  // into the pile first
  double commands[2] = {0.0, 0.0}, switches[2] = {0.0, 0.0};
  int round = 0;
  for (auto _ : state) {
    const int dir = (round / 10) % 2;  // 0: to particles, 1: to rigid
    for (std::size_t k = std::size_t(round % 10); k < ids.size(); k += 10) {
      const Representation r = w->representation(ids[k]);
      w->requestSwitch(
          ids[k], r == Representation::Rigid ? Representation::Particles : Representation::Rigid);
    }
    ++round;
    const HybridStepReport& rep = w->step();
    commands[dir] += rep.profile.commands;
    switches[dir] += double(rep.switches.size());
  }
  const double all = switches[0] + switches[1];
  state.counters["us_per_switch"] = all > 0 ? 1e3 * (commands[0] + commands[1]) / all : 0.0;
  state.counters["us_to_particles"] = switches[0] > 0 ? 1e3 * commands[0] / switches[0] : 0.0;
  state.counters["us_to_rigid"] = switches[1] > 0 ? 1e3 * commands[1] / switches[1] : 0.0;
  state.counters["switches_per_step"] = all / double(state.iterations());
}

BENCHMARK(BM_BulletPlain)->Arg(1000)->Iterations(3)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HybridAllRigid)->Arg(1000)->Iterations(3)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HybridMixed)->Arg(1000)->Iterations(1)->Unit(benchmark::kMillisecond);
// /100 keeps chimera_bench_smoke short (it skips /1000: 20 steps of up to 125k particles).
BENCHMARK(BM_SwitchStorm)->Arg(100)->Arg(1000)->Iterations(20)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace chimera::bench
