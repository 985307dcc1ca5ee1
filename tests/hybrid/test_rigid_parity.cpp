// With every body rigid, a HybridWorld is a plain btDiscreteDynamicsWorld: the same scene built
// by hand in Bullet, with the same settings and creation order, matches it bit for bit.
#include "hybrid_fixtures.h"

#include <btBulletDynamicsCommon.h>

#include <cstring>
#include <memory>
#include <vector>

namespace chimera::test {
namespace {

struct Spec {
  bool sphere;
  Vec3 half;  // box half extents; x = radius for a sphere
  float mass;
  Vec3 position;
  Quat orientation;
  Vec3 v, omega;
};

std::vector<Spec> pileScene() {
  std::vector<Spec> out;
  for (int i = 0; i < 48; ++i) {
    Spec s;
    s.sphere = i % 5 == 4;
    s.half = Vec3(0.2f + 0.05f * float(i % 3), 0.15f + 0.05f * float(i % 4), 0.25f);
    if (s.sphere) s.half.x() = 0.2f + 0.03f * float(i % 2);
    s.mass = 0.5f + 0.25f * float(i % 7);
    s.position = Vec3(-1.5f + 0.9f * float(i % 4), 0.6f + 0.7f * float(i / 4),
                      -0.5f + 0.8f * float((i / 2) % 2));
    s.orientation = Quat(Eigen::AngleAxisf(0.3f * float(i), Vec3(1, 2, 3).normalized()));
    s.v = Vec3(0.1f * float(i % 3) - 0.1f, -0.2f * float(i % 2), 0.05f * float(i % 5));
    s.omega = Vec3(0.5f * float(i % 2), -0.3f, 0.2f * float(i % 3));
    out.push_back(s);
  }
  return out;
}

// The plain Bullet program.
struct PlainBullet {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btRigidBody>> bodies;

  PlainBullet(const std::vector<Spec>& specs, bool multipoint) {
    if (multipoint) config.setPlaneConvexMultipointIterations(3, 3);
    world.setGravity(btVector3(0.0f, -9.81f, 0.0f));
    world.getSolverInfo().m_numIterations = 10;
    world.getSolverInfo().m_splitImpulse = 1;  // HybridSettings::rigidSplitImpulse
    world.getSolverInfo().m_splitImpulsePenetrationThreshold = 0.0f;
    addStatic(std::make_unique<btStaticPlaneShape>(btVector3(0, 1, 0), 0.0f),
              btTransform::getIdentity());
    addStatic(std::make_unique<btBoxShape>(btVector3(0.5f, 0.3f, 0.5f)),
              btTransform(btQuaternion::getIdentity(), btVector3(0.5f, 0.3f, 0.0f)));
    for (const Spec& s : specs) {
      std::unique_ptr<btCollisionShape> shape;
      if (s.sphere) {
        shape = std::make_unique<btSphereShape>(s.half.x());
      } else {
        auto box = std::make_unique<btBoxShape>(btVector3(s.half.x(), s.half.y(), s.half.z()));
        box->setMargin(std::min(0.04f, 0.1f * s.half.minCoeff()));
        shape = std::move(box);
      }
      btVector3 inertia(0, 0, 0);
      shape->calculateLocalInertia(s.mass, inertia);
      btRigidBody::btRigidBodyConstructionInfo info(s.mass, nullptr, shape.get(), inertia);
      info.m_startWorldTransform = btTransform(
          btQuaternion(s.orientation.x(), s.orientation.y(), s.orientation.z(), s.orientation.w()),
          btVector3(s.position.x(), s.position.y(), s.position.z()));
      info.m_friction = 0.5f;
      info.m_restitution = 0.0f;
      auto body = std::make_unique<btRigidBody>(info);
      body->setLinearVelocity(btVector3(s.v.x(), s.v.y(), s.v.z()));
      body->setAngularVelocity(btVector3(s.omega.x(), s.omega.y(), s.omega.z()));
      world.addRigidBody(body.get());
      shapes.push_back(std::move(shape));
      bodies.push_back(std::move(body));
    }
  }
  void addStatic(std::unique_ptr<btCollisionShape> shape, const btTransform& t) {
    btRigidBody::btRigidBodyConstructionInfo info(0.0f, nullptr, shape.get());
    info.m_startWorldTransform = t;
    info.m_friction = 0.5f;
    info.m_restitution = 0.0f;
    auto body = std::make_unique<btRigidBody>(info);
    world.addRigidBody(body.get());
    shapes.push_back(std::move(shape));
    bodies.push_back(std::move(body));
  }
  ~PlainBullet() {
    for (std::size_t i = bodies.size(); i-- > 0;) world.removeRigidBody(bodies[i].get());
  }
};

bool sameBits(const btVector3& a, const btVector3& b) {
  return std::memcmp(a.m_floats, b.m_floats, 3 * sizeof(float)) == 0;
}

class RigidParity : public ::testing::TestWithParam<bool> {};

TEST_P(RigidParity, AllRigidHybridWorldIsBitIdenticalToPlainBulletAfter300Steps) {
  const std::vector<Spec> specs = pileScene();
  PlainBullet plain(specs, GetParam());

  HybridSettings settings;
  settings.planeMultipointContacts = GetParam();
  HybridWorld hybrid(settings);
  hybrid.addStaticPlane(Vec3::UnitY(), 0.0f);
  hybrid.addStaticBox(Vec3(0.5f, 0.3f, 0.5f), Pose{Vec3(0.5f, 0.3f, 0.0f), Quat::Identity()});
  std::vector<BodyId> ids;
  for (const Spec& s : specs) {
    BodyDef d;
    d.shape = s.sphere ? bridge::ShapeDesc::sphere(s.half.x()) : bridge::ShapeDesc::box(s.half);
    d.mass = s.mass;
    d.pose = {s.position, s.orientation};
    d.linearVelocity = s.v;
    d.angularVelocity = s.omega;
    ids.push_back(hybrid.createBody(d));
  }

  for (int step = 0; step < 300; ++step) {
    plain.world.stepSimulation(1.0f / 60.0f, 0);
    hybrid.step();
  }
  int mismatches = 0;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const btRigidBody& a = *plain.bodies[i + 2];
    const btRigidBody& b = *hybrid.bulletBody(ids[i]);
    const bool same =
        sameBits(a.getWorldTransform().getOrigin(), b.getWorldTransform().getOrigin()) &&
        sameBits(a.getWorldTransform().getBasis()[0], b.getWorldTransform().getBasis()[0]) &&
        sameBits(a.getWorldTransform().getBasis()[1], b.getWorldTransform().getBasis()[1]) &&
        sameBits(a.getWorldTransform().getBasis()[2], b.getWorldTransform().getBasis()[2]) &&
        sameBits(a.getLinearVelocity(), b.getLinearVelocity()) &&
        sameBits(a.getAngularVelocity(), b.getAngularVelocity());
    if (!same) ++mismatches;
  }
  EXPECT_EQ(mismatches, 0);
  // The pile has settled on the ground: the scene really collided.
  EXPECT_LT(hybrid.centerOfMass(ids.back()).y(), 3.0f);
}

INSTANTIATE_TEST_SUITE_P(PlaneContacts, RigidParity, ::testing::Values(true, false),
                         [](const auto& p) { return p.param ? "Multipoint" : "Default"; });

}  // namespace
}  // namespace chimera::test
