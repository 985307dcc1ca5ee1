// BM_BulletSoftLattice: the lattice of lattice.h as a Bullet btSoftBody, for comparison with
// BM_PbdDistanceLattice. Same particles (mass 1 kg, the same four pinned with mass 0), the same
// links in the same order, the same step (1/60 s, one call, single thread), and the same number
// of projections of every link per step: piterations = 10 sweeps of PSolve_Links in Bullet
// against 10 sub-steps x 1 iteration in ours.
//
// What Bullet does per stepSimulation(1/60, 0) besides the 10 link sweeps (Bullet 3.24,
// btSoftRigidDynamicsWorld + btDefaultSoftBodySolver, default btSoftBody::Config):
// - btDiscreteDynamicsWorld's rigid pipeline on an empty rigid set, and the broadphase update of
//   the soft body's AABB (one proxy);
// - predictMotion: gravity and integration of every node (once per step, not per sub-step),
//   updateBounds, a btDbvt leaf update of every node (cheap while nodes stay inside their
//   fattened leaf), optimizeIncremental(1) of the node tree;
// - solveConstraints: one "prepare links" pass (m_c2, m_c3 per link), the anchor and contact
//   solvers of the position sequence (empty here), the velocity update of every node;
// - soft-rigid collision (no rigid bodies: nothing found) and integrateMotion/updateNormals
//   (no faces).
// Bullet's link projection is a sqrt-free first-order approximation (Jakobsen-style, using
// |d|^2 instead of |d|), whereas ours is the exact XPBD distance projection with a lambda per
// constraint, and ours predicts and updates velocities in each of the 10 sub-steps. So per link
// projection Bullet does less arithmetic; the comparison counts projections all the same.

#include <BulletSoftBody/btSoftBody.h>
#include <BulletSoftBody/btSoftBodyRigidBodyCollisionConfiguration.h>
#include <BulletSoftBody/btSoftRigidDynamicsWorld.h>
#include <benchmark/benchmark.h>
#include <btBulletDynamicsCommon.h>

#include <cmath>
#include <memory>
#include <vector>

#include "lattice.h"

namespace chimera::bench {
namespace {

constexpr float kSpacing = 0.1f;  // m, as in pbd_lattice_bench.cpp
constexpr float kDt = 1.0f / 60.0f;
constexpr int kIterations = 10;

// Owns every Bullet object of the scene, destroyed in reverse order of construction; the soft
// body is taken out of the world before it is deleted.
class BulletLatticeScene {
 public:
  explicit BulletLatticeScene(const Lattice& lattice)
      : dispatcher_(&config_), world_(&dispatcher_, &broadphase_, &solver_, &config_) {
    const btVector3 gravity(0.0f, -9.81f, 0.0f);
    world_.setGravity(gravity);
    world_.getWorldInfo().m_gravity = gravity;

    std::vector<btVector3> x;
    std::vector<btScalar> m(lattice.positions.size(), 1.0f);
    x.reserve(lattice.positions.size());
    for (const pbd::Vec3& p : lattice.positions) x.emplace_back(p.x(), p.y(), p.z());
    body_ = std::make_unique<btSoftBody>(&world_.getWorldInfo(), static_cast<int>(x.size()),
                                         x.data(), m.data());
    body_->m_links.reserve(static_cast<int>(lattice.links.size()));
    for (const LatticeLink& l : lattice.links) {
      body_->appendLink(static_cast<int>(l.a), static_cast<int>(l.b));
    }
    for (std::uint32_t i : lattice.pinned) body_->setMass(static_cast<int>(i), 0.0f);
    body_->m_cfg.piterations = kIterations;
    world_.addSoftBody(body_.get());
  }
  ~BulletLatticeScene() { world_.removeSoftBody(body_.get()); }
  BulletLatticeScene(const BulletLatticeScene&) = delete;
  BulletLatticeScene& operator=(const BulletLatticeScene&) = delete;

  void step() { world_.stepSimulation(kDt, 0); }
  int links() const { return body_->m_links.size(); }
  int nodes() const { return body_->m_nodes.size(); }
  std::vector<pbd::Vec3> positions() const {
    std::vector<pbd::Vec3> x;
    x.reserve(static_cast<std::size_t>(body_->m_nodes.size()));
    for (int i = 0; i < body_->m_nodes.size(); ++i) {
      const btVector3& p = body_->m_nodes[i].m_x;
      x.emplace_back(p.x(), p.y(), p.z());
    }
    return x;
  }
  bool finite() const {
    for (int i = 0; i < body_->m_nodes.size(); ++i) {
      const btVector3& x = body_->m_nodes[i].m_x;
      if (!std::isfinite(x.x()) || !std::isfinite(x.y()) || !std::isfinite(x.z())) return false;
    }
    return true;
  }

 private:
  btSoftBodyRigidBodyCollisionConfiguration config_;
  btCollisionDispatcher dispatcher_;
  btDbvtBroadphase broadphase_;
  btSequentialImpulseConstraintSolver solver_;
  btSoftRigidDynamicsWorld world_;
  std::unique_ptr<btSoftBody> body_;
};

void BM_BulletSoftLattice(benchmark::State& state) {
  const int r = static_cast<int>(state.range(0));
  const Lattice lattice = makeLattice(r, kSpacing, pbd::Vec3(0.0f, 1.0f, 0.0f));
  // On the heap: the scene is large, and C++17 aligned new honours Bullet's 16-byte alignment.
  auto scene = std::make_unique<BulletLatticeScene>(lattice);

  for (auto _ : state) {
    scene->step();
    benchmark::ClobberMemory();
  }

  if (!scene->finite()) state.SkipWithError("Bullet lattice went non-finite");
  const auto links = static_cast<double>(scene->links());
  state.counters["particles"] = static_cast<double>(scene->nodes());
  state.counters["constraints"] = links;
  state.counters["mean_strain"] = meanStrain(lattice, scene->positions());
  state.counters["proj_per_s"] =
      benchmark::Counter(links * kIterations, benchmark::Counter::kIsIterationInvariantRate);
}

BENCHMARK(BM_BulletSoftLattice)->Arg(20)->Arg(32)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace chimera::bench
