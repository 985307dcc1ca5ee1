// ProxyPairCache (hybrid/source/pair_cache.h) is Bullet's btHashedOverlappingPairCache with a
// pair list per proxy: after any sequence of additions and removals it must hold the same pairs
// in the same array order as Bullet's cache, free the pairs' collision algorithms in the same
// order, and a Bullet world using it must evolve bit for bit as one using Bullet's cache while
// bodies leave and re-enter it.
#include "pair_cache.h"

#include <btBulletDynamicsCommon.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>
#include <random>
#include <vector>

namespace chimera::test {
namespace {

// A collision algorithm that only logs its destruction: the order in which a cache frees the
// algorithms of its pairs decides the dispatcher's manifold order, hence Bullet's solver order.
struct LoggedAlgorithm : btCollisionAlgorithm {
  LoggedAlgorithm(const btCollisionAlgorithmConstructionInfo& ci, int tag, std::vector<int>* log)
      : btCollisionAlgorithm(ci), tag_(tag), log_(log) {}
  ~LoggedAlgorithm() override { log_->push_back(tag_); }
  void processCollision(const btCollisionObjectWrapper*, const btCollisionObjectWrapper*,
                        const btDispatcherInfo&, btManifoldResult*) override {}
  btScalar calculateTimeOfImpact(btCollisionObject*, btCollisionObject*, const btDispatcherInfo&,
                                 btManifoldResult*) override {
    return 1.0f;
  }
  void getAllContactManifolds(btManifoldArray&) override {}
  int tag_;
  std::vector<int>* log_;
};

// Bullet's cache and ours, fed the same calls on the same proxies.
struct TwinCaches {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btHashedOverlappingPairCache bullet;
  detail::ProxyPairCache ours;
  std::vector<btBroadphaseProxy> proxies;
  std::vector<int> bulletLog, ourLog;
  int nextTag = 0;

  explicit TwinCaches(int n) {
    proxies.reserve(std::size_t(n));
    for (int i = 0; i < n; ++i) {
      proxies.emplace_back(btVector3(0, 0, 0), btVector3(1, 1, 1), nullptr, 1, -1);
      proxies.back().m_uniqueId = i + 1;
    }
  }
  // Both caches' pair at (a, b) gets an algorithm with the same tag (if it has none).
  void giveAlgorithm(int a, int b) {
    btBroadphasePair* p = bullet.findPair(&proxies[std::size_t(a)], &proxies[std::size_t(b)]);
    btBroadphasePair* q = ours.findPair(&proxies[std::size_t(a)], &proxies[std::size_t(b)]);
    ASSERT_EQ(p == nullptr, q == nullptr);
    if (p == nullptr || p->m_algorithm != nullptr) return;
    btCollisionAlgorithmConstructionInfo ci(&dispatcher, 0);
    const int tag = nextTag++;
    p->m_algorithm = new (dispatcher.allocateCollisionAlgorithm(sizeof(LoggedAlgorithm)))
        LoggedAlgorithm(ci, tag, &bulletLog);
    q->m_algorithm = new (dispatcher.allocateCollisionAlgorithm(sizeof(LoggedAlgorithm)))
        LoggedAlgorithm(ci, tag, &ourLog);
  }
  // Same pairs, same order, same algorithm tags, and our lists agree with the array.
  void expectSame() const {
    const btBroadphasePairArray& a = bullet.getOverlappingPairArray();
    const btBroadphasePairArray& b = ours.getOverlappingPairArray();
    ASSERT_EQ(a.size(), b.size());
    for (int i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a[i].m_pProxy0, b[i].m_pProxy0) << "pair " << i;
      ASSERT_EQ(a[i].m_pProxy1, b[i].m_pProxy1) << "pair " << i;
      ASSERT_EQ(a[i].m_algorithm == nullptr, b[i].m_algorithm == nullptr) << "pair " << i;
      if (a[i].m_algorithm != nullptr) {
        ASSERT_EQ(static_cast<LoggedAlgorithm*>(a[i].m_algorithm)->tag_,
                  static_cast<LoggedAlgorithm*>(b[i].m_algorithm)->tag_);
      }
    }
    ASSERT_EQ(bulletLog, ourLog);
    ASSERT_TRUE(ours.consistent());
    for (const btBroadphaseProxy& p : proxies) {
      std::size_t count = 0;
      for (int i = 0; i < a.size(); ++i) count += a[i].m_pProxy0 == &p || a[i].m_pProxy1 == &p;
      ASSERT_EQ(ours.pairCountOf(&p), count);
    }
  }
  ~TwinCaches() {
    for (btBroadphaseProxy& p : proxies) {
      bullet.cleanProxyFromPairs(&p, &dispatcher);
      ours.cleanProxyFromPairs(&p, &dispatcher);
    }
  }
};

// Removes every pair whose uid sum is divisible by 3 (a walk that removes as it goes).
struct RemoveSome : btOverlapCallback {
  bool processOverlap(btBroadphasePair& pair) override {
    return (pair.m_pProxy0->m_uniqueId + pair.m_pProxy1->m_uniqueId) % 3 == 0;
  }
};

TEST(PairCache, SamePairsAndOrderAsBulletAfterRandomAddsAndRemovals) {
  // 40 proxies, 20,000 random operations: dense enough that removals hit pairs in the middle
  // and at the end of the array, lists of up to ~30 pairs, and the hash tables grow.
  TwinCaches t(40);
  std::mt19937 rng(1234);
  std::uniform_int_distribution<int> proxy(0, 39), op(0, 99);
  for (int k = 0; k < 20000; ++k) {
    const int a = proxy(rng);
    int b = proxy(rng);
    if (b == a) b = (a + 1) % 40;
    btBroadphaseProxy* pa = &t.proxies[std::size_t(a)];
    btBroadphaseProxy* pb = &t.proxies[std::size_t(b)];
    const int o = op(rng);
    if (o < 55) {
      t.bullet.addOverlappingPair(pa, pb);
      t.ours.addOverlappingPair(pa, pb);
      if (o < 35) t.giveAlgorithm(a, b);
    } else if (o < 85) {
      t.bullet.removeOverlappingPair(pa, pb, &t.dispatcher);
      t.ours.removeOverlappingPair(pa, pb, &t.dispatcher);
    } else if (o < 97) {
      // What btCollisionWorld::removeCollisionObject and btDbvtBroadphase::destroyProxy do.
      t.bullet.cleanProxyFromPairs(pa, &t.dispatcher);
      t.ours.cleanProxyFromPairs(pa, &t.dispatcher);
      ASSERT_EQ(t.bulletLog, t.ourLog);
      t.bullet.removeOverlappingPairsContainingProxy(pa, &t.dispatcher);
      t.ours.removeOverlappingPairsContainingProxy(pa, &t.dispatcher);
      ASSERT_EQ(t.ours.pairCountOf(pa), 0u);
    } else {
      RemoveSome cb;
      t.bullet.processAllOverlappingPairs(&cb, &t.dispatcher);
      t.ours.processAllOverlappingPairs(&cb, &t.dispatcher);
    }
    ASSERT_NO_FATAL_FAILURE(t.expectSame()) << "after operation " << k;
  }
  EXPECT_GT(t.ourLog.size(), 1000u);  // the algorithms' free order was really exercised
}

TEST(PairCache, RemovingAProxyWithManyPairsKeepsBulletsOrder) {
  // One proxy paired with all others, interleaved with pairs it is not in, then removed: the
  // swap-with-last moves its own pairs into the slots it frees.
  TwinCaches t(64);
  for (int i = 1; i < 64; ++i) {
    t.bullet.addOverlappingPair(&t.proxies[0], &t.proxies[std::size_t(i)]);
    t.ours.addOverlappingPair(&t.proxies[0], &t.proxies[std::size_t(i)]);
    t.giveAlgorithm(0, i);
    const int j = 1 + (i * 7) % 63;
    if (j == i) continue;
    t.bullet.addOverlappingPair(&t.proxies[std::size_t(i)], &t.proxies[std::size_t(j)]);
    t.ours.addOverlappingPair(&t.proxies[std::size_t(i)], &t.proxies[std::size_t(j)]);
    t.giveAlgorithm(i, j);
  }
  ASSERT_EQ(t.ours.pairCountOf(&t.proxies[0]), 63u);
  t.bullet.cleanProxyFromPairs(&t.proxies[0], &t.dispatcher);
  t.ours.cleanProxyFromPairs(&t.proxies[0], &t.dispatcher);
  t.bullet.removeOverlappingPairsContainingProxy(&t.proxies[0], &t.dispatcher);
  t.ours.removeOverlappingPairsContainingProxy(&t.proxies[0], &t.dispatcher);
  EXPECT_EQ(t.ourLog.size(), 63u);
  t.expectSame();
}

// A pile of boxes in two Bullet worlds, one with Bullet's pair cache and one with ours; every
// few steps bodies leave the world and others come back (what switches do).
struct PileWorld {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  std::unique_ptr<detail::ProxyPairCache> cache;
  std::unique_ptr<btDbvtBroadphase> broadphase;
  btSequentialImpulseConstraintSolver solver;
  std::unique_ptr<btDiscreteDynamicsWorld> world;
  btStaticPlaneShape ground{btVector3(0, 1, 0), 0.0f};
  btBoxShape box{btVector3(0.25f, 0.25f, 0.25f)};
  std::unique_ptr<btRigidBody> floor;
  std::vector<std::unique_ptr<btRigidBody>> bodies;
  std::vector<bool> inWorld;

  explicit PileWorld(bool ours) {
    if (ours) cache = std::make_unique<detail::ProxyPairCache>();
    broadphase = std::make_unique<btDbvtBroadphase>(cache.get());
    world =
        std::make_unique<btDiscreteDynamicsWorld>(&dispatcher, broadphase.get(), &solver, &config);
    world->setGravity(btVector3(0, -9.81f, 0));
    floor = std::make_unique<btRigidBody>(0.0f, nullptr, &ground);
    world->addRigidBody(floor.get());
    btVector3 inertia;
    box.calculateLocalInertia(1.0f, inertia);
    for (int i = 0; i < 120; ++i) {
      btRigidBody::btRigidBodyConstructionInfo info(1.0f, nullptr, &box, inertia);
      info.m_startWorldTransform.setIdentity();
      info.m_startWorldTransform.setOrigin(btVector3(0.55f * float(i % 5) - 1.1f,
                                                     0.3f + 0.55f * float(i / 25),
                                                     0.55f * float((i / 5) % 5) - 1.1f));
      info.m_startWorldTransform.setRotation(
          btQuaternion(btVector3(1, 2, 3).normalized(), 0.05f * float(i % 7)));
      bodies.push_back(std::make_unique<btRigidBody>(info));
      world->addRigidBody(bodies.back().get());
      inWorld.push_back(true);
    }
  }
  ~PileWorld() {
    for (std::size_t i = bodies.size(); i-- > 0;)
      if (inWorld[i]) world->removeRigidBody(bodies[i].get());
    world->removeRigidBody(floor.get());
  }
  void toggle(std::size_t i) {
    if (inWorld[i])
      world->removeRigidBody(bodies[i].get());
    else
      world->addRigidBody(bodies[i].get());
    inWorld[i] = !inWorld[i];
  }
};

bool sameBits(const btTransform& a, const btTransform& b) {
  return std::memcmp(&a, &b, sizeof(btTransform)) == 0;
}

TEST(PairCache, BulletWorldBitIdenticalWhileBodiesLeaveAndReturn) {
  PileWorld plain(false), ours(true);
  std::mt19937 rng(99);
  std::uniform_int_distribution<std::size_t> pick(0, 119);
  int maxPairs = 0;
  for (int s = 0; s < 240; ++s) {
    if (s >= 30 && s % 3 == 0)
      for (int k = 0; k < 6; ++k) {
        const std::size_t i = pick(rng);
        plain.toggle(i);
        ours.toggle(i);
      }
    plain.world->stepSimulation(1.0f / 60.0f, 0);
    ours.world->stepSimulation(1.0f / 60.0f, 0);
    const btBroadphasePairArray& a =
        plain.broadphase->getOverlappingPairCache()->getOverlappingPairArray();
    const btBroadphasePairArray& b = ours.cache->getOverlappingPairArray();
    ASSERT_EQ(a.size(), b.size()) << "step " << s;
    maxPairs = std::max(maxPairs, a.size());
    for (int i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a[i].m_pProxy0->m_uniqueId, b[i].m_pProxy0->m_uniqueId) << "step " << s;
      ASSERT_EQ(a[i].m_pProxy1->m_uniqueId, b[i].m_pProxy1->m_uniqueId) << "step " << s;
    }
    ASSERT_TRUE(ours.cache->consistent()) << "step " << s;
    for (std::size_t i = 0; i < plain.bodies.size(); ++i) {
      ASSERT_TRUE(
          sameBits(plain.bodies[i]->getWorldTransform(), ours.bodies[i]->getWorldTransform()))
          << "body " << i << " step " << s;
      ASSERT_EQ(plain.bodies[i]->getLinearVelocity().x(), ours.bodies[i]->getLinearVelocity().x());
    }
  }
  EXPECT_GT(maxPairs, 200);  // a real pile: many pairs, most bodies in several
  // The pile did change: bodies moved and touched (otherwise the comparison is trivial).
  EXPECT_LT(plain.bodies[100]->getWorldTransform().getOrigin().y(), 2.0f);
}

}  // namespace
}  // namespace chimera::test
