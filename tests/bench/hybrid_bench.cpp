// HybridWorld benchmarks: the cost of the hybrid layer on an all-rigid pile against plain
// Bullet (BM_BulletPlain vs BM_HybridAllRigid, target ratio <= 1.05), the same pile with 10 % of
// the boxes as clusters (BM_HybridMixed), and the cost of switching (BM_SwitchStorm). Every run
// steps a fresh scene the same fixed number of steps, so the runs compare the same physics.
//
// Two sizes (tests/bench/README.md, "Scale"): /1000, a 10 x 10 footprint 10 boxes high, timed
// from the drop (240 steps; the mixed pile 30); /10000, a 50 x 50 footprint 4 boxes high,
// settled untimed first and then timed over kScaleSteps steps of the resting pile, the state a
// game spends its time in.

#include <benchmark/benchmark.h>
#include <btBulletDynamicsCommon.h>
#include <chimera/hybrid/hybrid.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <map>
#include <memory>
#include <vector>

namespace chimera::bench {
namespace {

constexpr float kHalf = 0.25f;
constexpr int kSteps = 240;      // 4 s at 60 Hz: falling, impact, pile
constexpr int kMixedSteps = 30;  // the particle step dominates: a shorter run of the same pile
// /10000: the top layer (2.3 m) lands after ~0.6 s and the pile rests by ~1.5 s; 120 steps
// (2 s) settle it (its largest speed then is the counter settled_max_speed), before Bullet's
// deactivation (2 s below its sleeping thresholds) puts islands to sleep. Then 30 steps (0.5 s)
// are timed: a Bullet step of this pile is 0.11-0.16 s of CPU, so a repetition of the plain or
// all-rigid pile settles and times in about half a minute, and three stay within minutes.
// The mixed pile settles all rigid, then every tenth box turns into particles and it settles
// kScaleSwitchSettle steps more: a resting pile with 10 % clusters.
constexpr int kScaleBodies = 10000;
constexpr int kScaleSettle = 120;
constexpr int kScaleSwitchSettle = 30;
constexpr int kScaleSteps = 30;

// Boxes per side of the pile's footprint: 10 up to 1000 boxes (10 high), 50 at 10,000 (4 high).
int pileSide(int n) {
  return n <= 1000 ? 10 : int(std::ceil(std::sqrt(double(n) / 4.0)));
}

// Box i of an n-box pile: a side x N x side lattice, spacing 0.6 m, a little rotated.
Pose pileSlot(int i, int n) {
  const int side = pileSide(n);
  const int x = i % side, z = (i / side) % side, y = i / (side * side);
  const float offset = 0.3f * float(side - 1);
  return {Vec3(0.6f * float(x) - offset, 0.5f + 0.6f * float(y), 0.6f * float(z) - offset),
          Quat(Eigen::AngleAxisf(0.1f * float(i % 7), Vec3(1, 2, 3).normalized()))};
}

// Mean height and largest speed of a Bullet world's dynamic bodies, and how many are awake: the
// plain and hybrid piles report the same numbers when they simulate the same thing.
struct PileState {
  double meanHeight = 0.0, maxSpeed = 0.0, awake = 0.0;
};
PileState pileState(const btDiscreteDynamicsWorld& world) {
  PileState s;
  double n = 0.0;
  const btCollisionObjectArray& objects = world.getCollisionObjectArray();
  for (int k = 0; k < objects.size(); ++k) {
    const btRigidBody* b = btRigidBody::upcast(objects[k]);
    if (b == nullptr || b->getInvMass() == 0.0f) continue;
    n += 1.0;
    s.meanHeight += double(b->getCenterOfMassPosition().y());
    s.maxSpeed = std::max(s.maxSpeed, double(b->getLinearVelocity().length()));
    s.awake += b->isActive() ? 1.0 : 0.0;
  }
  if (n > 0.0) s.meanHeight /= n;
  return s;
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
    world->getSolverInfo().m_splitImpulse = 1;  // as HybridSettings::rigidSplitImpulse
    world->getSolverInfo().m_splitImpulsePenetrationThreshold = 0.0f;
    btRigidBody::btRigidBodyConstructionInfo g(0.0f, nullptr, &ground);
    bodies.push_back(std::make_unique<btRigidBody>(g));
    world->addRigidBody(bodies.back().get());
    btVector3 inertia;
    box.setMargin(0.025f);
    box.calculateLocalInertia(1.0f, inertia);
    for (int i = 0; i < n; ++i) {
      const Pose p = pileSlot(i, n);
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
    d.pose = pileSlot(i, n);
    // Every (n / clusters)-th box is a cluster, spread through the pile.
    d.representation =
        clusters > 0 && i % (n / clusters) == 0 ? Representation::Particles : Representation::Rigid;
    const BodyId id = w->createBody(d);
    if (ids) ids->push_back(id);
  }
  return w;
}

// The particle world's heap bytes per live particle (ParticleWorld::memoryUsage).
void countBytes(benchmark::State& state, const pbd::ParticleWorld& particles) {
  const double n = particles.particleCount();
  const pbd::MemoryUsage u = particles.memoryUsage();
  state.counters["bytes_per_particle"] = n > 0 ? double(u.total()) / n : 0.0;
  state.counters["bytes_particle_arrays"] = n > 0 ? double(u.particles) / n : 0.0;
  state.counters["bytes_contacts"] = n > 0 ? double(u.contacts) / n : 0.0;
}

// ---- 10,000 bodies: a settled pile (tests/bench/README.md, "Scale") -------------------------

// After the timed loop: ms per timed step, and the pile's state after the settle and the run.
void countPile(benchmark::State& state, const PileState& settled, const PileState& end) {
  state.counters["ms_per_step"] =
      benchmark::Counter(double(state.iterations()) * kScaleSteps,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["settled_max_speed"] = settled.maxSpeed;
  state.counters["awake"] = end.awake;
  state.counters["mean_height"] = end.meanHeight;
}

void plainSettled(benchmark::State& state, int n) {
  PileState settled, end;
  for (auto _ : state) {
    state.PauseTiming();
    auto pile = std::make_unique<PlainPile>(n);
    for (int s = 0; s < kScaleSettle; ++s) pile->world->stepSimulation(1.0f / 60.0f, 0);
    settled = pileState(*pile->world);
    state.ResumeTiming();
    for (int s = 0; s < kScaleSteps; ++s) pile->world->stepSimulation(1.0f / 60.0f, 0);
    state.PauseTiming();
    end = pileState(*pile->world);
    pile.reset();
    state.ResumeTiming();
  }
  countPile(state, settled, end);
}

void allRigidSettled(benchmark::State& state, int n) {
  PileState settled, end;
  for (auto _ : state) {
    state.PauseTiming();
    auto w = hybridPile(n, 0);
    for (int s = 0; s < kScaleSettle; ++s) w->step();
    settled = pileState(*w->bulletWorld());
    state.ResumeTiming();
    for (int s = 0; s < kScaleSteps; ++s) w->step();
    state.PauseTiming();
    end = pileState(*w->bulletWorld());
    w.reset();
    state.ResumeTiming();
  }
  countPile(state, settled, end);
}

// CPU time of the calling thread, ms.
double threadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * double(t.tv_sec) + 1e-6 * double(t.tv_nsec);
}

// Plain Bullet and all-rigid HybridWorld on the same settled pile, stepped in turn and each step
// timed by the thread's CPU clock, so that the load of the shared machine, which drifts by tens
// of per cent between repetitions, falls on both alike. ratio: summed hybrid / summed plain CPU
// time; median_step_ratio: the median over the steps of each step's ratio.
void BM_HybridAllRigidPaired(benchmark::State& state) {
  const int n = int(state.range(0));
  double plainMs = 0.0, hybridMs = 0.0;
  std::vector<double> ratios;
  PileState plainEnd, hybridEnd;
  for (auto _ : state) {
    state.PauseTiming();
    auto pile = std::make_unique<PlainPile>(n);
    auto w = hybridPile(n, 0);
    for (int s = 0; s < kScaleSettle; ++s) {
      pile->world->stepSimulation(1.0f / 60.0f, 0);
      w->step();
    }
    state.ResumeTiming();
    for (int s = 0; s < kScaleSteps; ++s) {
      const double t0 = threadCpuMs();
      pile->world->stepSimulation(1.0f / 60.0f, 0);
      const double t1 = threadCpuMs();
      w->step();
      const double t2 = threadCpuMs();
      plainMs += t1 - t0;
      hybridMs += t2 - t1;
      ratios.push_back((t2 - t1) / (t1 - t0));
    }
    state.PauseTiming();
    plainEnd = pileState(*pile->world);
    hybridEnd = pileState(*w->bulletWorld());
    w.reset();
    pile.reset();
    state.ResumeTiming();
  }
  std::sort(ratios.begin(), ratios.end());
  const double steps = double(state.iterations()) * kScaleSteps;
  state.counters["plain_ms"] = plainMs / steps;
  state.counters["hybrid_ms"] = hybridMs / steps;
  state.counters["ratio"] = hybridMs / plainMs;
  state.counters["median_step_ratio"] = ratios.empty() ? 0.0 : ratios[ratios.size() / 2];
  // 1 when the two piles ended in the same state (they are bit-identical step for step).
  state.counters["same_state"] =
      plainEnd.meanHeight == hybridEnd.meanHeight && plainEnd.maxSpeed == hybridEnd.maxSpeed ? 1.0
                                                                                             : 0.0;
}

// The mixed pile's settle costs minutes (125,000 particles): it runs once per process and is
// kept as a snapshot; each iteration restores it into a fresh world (restored worlds step bit
// for bit alike, hybrid/README.md "Snapshots"), so every repetition times the same 30 steps.
void mixedSettled(benchmark::State& state, int n) {
  static std::map<int, std::pair<std::vector<std::uint8_t>, PileState>> settledPiles;
  auto found = settledPiles.find(n);
  if (found == settledPiles.end()) {
    std::vector<BodyId> ids;
    auto w = hybridPile(n, 0, &ids);
    for (int s = 0; s < kScaleSettle; ++s) w->step();
    for (std::size_t k = 0; k < ids.size(); k += 10)
      w->requestSwitch(ids[k], Representation::Particles);
    for (int s = 0; s < kScaleSwitchSettle; ++s) w->step();
    found = settledPiles.emplace(n, std::make_pair(w->saveSnapshot(), pileState(*w->bulletWorld())))
                .first;
  }
  double gather = 0.0, particles = 0.0;
  std::unique_ptr<HybridWorld> w;
  for (auto _ : state) {
    state.PauseTiming();
    w = std::make_unique<HybridWorld>();
    w->restoreSnapshot(found->second.first);
    state.ResumeTiming();
    for (int s = 0; s < kScaleSteps; ++s) {
      const StepProfile& p = w->step().profile;
      gather += p.gather;
      particles += p.particleStep;
    }
  }
  const double steps = double(state.iterations()) * kScaleSteps;
  countPile(state, found->second.second, pileState(*w->bulletWorld()));
  state.counters["gather_ms"] = gather / steps;
  state.counters["particle_ms"] = particles / steps;
  state.counters["particles"] = double(w->particleWorld().particleCount());
  countBytes(state, w->particleWorld());
}

// /1000 from the drop; /10000 settled first (plainSettled).
void BM_BulletPlain(benchmark::State& state) {
  if (state.range(0) >= kScaleBodies) return plainSettled(state, int(state.range(0)));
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
  if (state.range(0) >= kScaleBodies) return allRigidSettled(state, int(state.range(0)));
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
  const int n = int(state.range(0));
  if (n >= kScaleBodies) return mixedSettled(state, n);
  double gather = 0.0, particles = 0.0;
  std::unique_ptr<HybridWorld> w;
  for (auto _ : state) {
    state.PauseTiming();
    w = hybridPile(n, n / 10);
    state.ResumeTiming();
    for (int s = 0; s < kMixedSteps; ++s) {
      const StepProfile& p = w->step().profile;
      gather += p.gather;
      particles += p.particleStep;
    }
  }
  const double steps = double(state.iterations()) * kMixedSteps;
  state.counters["ms_per_step"] =
      benchmark::Counter(steps, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["gather_ms"] = gather / steps;
  state.counters["particle_ms"] = particles / steps;
  countBytes(state, w->particleWorld());
}

// 100 switches a step in a 1000-body pile: bodies k, k+10, ... alternate representation. The
// first 10 rounds turn every body into particles (125 each), the next 10 turn them back, so the
// removals of groups come from a world of up to 125,000 particles. `us_per_switch` is the
// commands stage's wall time per switch (StepProfile::commands, which excludes the energy
// ledger's samples: `ledger_ms_per_step`).
void BM_SwitchStorm(benchmark::State& state) {
  std::vector<BodyId> ids;
  auto w = hybridPile(int(state.range(0)), 0, &ids);
  for (int s = 0; s < 60; ++s) w->step();  // into the pile first
  double commands[2] = {0.0, 0.0}, switches[2] = {0.0, 0.0}, ledger = 0.0;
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
    ledger += rep.profile.ledger;
  }
  const double all = switches[0] + switches[1];
  state.counters["us_per_switch"] = all > 0 ? 1e3 * (commands[0] + commands[1]) / all : 0.0;
  state.counters["us_to_particles"] = switches[0] > 0 ? 1e3 * commands[0] / switches[0] : 0.0;
  state.counters["us_to_rigid"] = switches[1] > 0 ? 1e3 * commands[1] / switches[1] : 0.0;
  state.counters["switches_per_step"] = all / double(state.iterations());
  // The energy ledger's samples (on by default), which `commands` excludes: O(world) per step.
  state.counters["ledger_ms_per_step"] = ledger / double(state.iterations());
}

BENCHMARK(BM_BulletPlain)->Arg(1000)->Iterations(3)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HybridAllRigid)->Arg(1000)->Iterations(3)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HybridMixed)->Arg(1000)->Iterations(1)->Unit(benchmark::kMillisecond);
// /10000: one iteration each; the settle is untimed but not free (minutes in all).
BENCHMARK(BM_BulletPlain)->Arg(kScaleBodies)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HybridAllRigid)->Arg(kScaleBodies)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HybridMixed)->Arg(kScaleBodies)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HybridAllRigidPaired)->Arg(kScaleBodies)->Iterations(1)->Unit(benchmark::kMillisecond);
// /100 keeps chimera_bench_smoke short (it skips /1000: 20 steps of up to 125k particles).
BENCHMARK(BM_SwitchStorm)->Arg(100)->Arg(1000)->Iterations(20)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace chimera::bench
