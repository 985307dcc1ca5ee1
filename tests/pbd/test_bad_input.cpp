// Bad input: a clear chimera::Error naming the field and the value, and a world left exactly
// as it was.
#include <gtest/gtest.h>

#include <cmath>

#include "pbd_fixtures.h"

namespace chimera::pbd {
namespace {

using test::cube;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// Expects `f` to throw chimera::Error whose message contains every fragment.
template <class F>
void expectError(F&& f, std::initializer_list<const char*> fragments) {
  try {
    f();
    ADD_FAILURE() << "no error thrown";
  } catch (const Error& e) {
    for (const char* frag : fragments)
      EXPECT_NE(std::string(e.what()).find(frag), std::string::npos)
          << "message '" << e.what() << "' lacks '" << frag << "'";
  }
}

// A snapshot of everything observable, to check that a failed call changed nothing.
struct Snapshot {
  std::vector<GroupHandle> groups;
  std::vector<Vec3> x, v;
  bool operator==(const Snapshot&) const = default;
};
Snapshot snapshot(const ParticleWorld& w) {
  Snapshot s{w.groups(), {}, {}};
  for (GroupHandle g : s.groups) {
    s.x.insert(s.x.end(), w.positions(g).begin(), w.positions(g).end());
    s.v.insert(s.v.end(), w.velocities(g).begin(), w.velocities(g).end());
  }
  return s;
}

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    good = world.addGroup(cube(2, 0.05f, Vec3(0, 1, 0)));
    world.step(1.0f / 60.0f);
    before = snapshot(world);
  }
  void TearDown() override { EXPECT_TRUE(snapshot(world) == before) << "the world changed"; }
  ParticleWorld world;
  GroupHandle good;
  Snapshot before;
};

TEST_F(BadInput, NonFiniteParticleFields) {
  GroupDef def = cube(2, 0.05f, Vec3::Zero());
  def.particles[3].position.y() = kNaN;
  expectError([&] { world.addGroup(def); }, {"particles[3].position", "nan"});
  def = cube(2, 0.05f, Vec3::Zero());
  def.particles[1].velocity.x() = kInf;
  expectError([&] { world.addGroup(def); }, {"particles[1].velocity", "inf"});
}

TEST_F(BadInput, ZeroOrNegativeMassAndRadius) {
  GroupDef def = cube(2, 0.05f, Vec3::Zero());
  def.particles[2].mass = 0.0f;
  expectError([&] { world.addGroup(def); }, {"particles[2].mass", "> 0", "got 0"});
  def = cube(2, 0.05f, Vec3::Zero());
  def.particles[0].mass = -1.0f;
  expectError([&] { world.addGroup(def); }, {"particles[0].mass", "-1"});
  def = cube(2, 0.05f, Vec3::Zero());
  def.particles[5].radius = -0.1f;
  expectError([&] { world.addGroup(def); }, {"particles[5].radius", "-0.1"});
  def = cube(2, 0.05f, Vec3::Zero());
  def.particles[5].radius = kNaN;
  expectError([&] { world.addGroup(def); }, {"particles[5].radius"});
}

TEST_F(BadInput, EmptyGroupAndBadIndices) {
  expectError([&] { world.addGroup(GroupDef{}); }, {"particles must not be empty"});
  GroupDef def = cube(2, 0.05f, Vec3::Zero());
  def.distances.push_back({0, 8});
  expectError([&] { world.addGroup(def); }, {"distances[0].b", "8", "out of range"});
  def = cube(2, 0.05f, Vec3::Zero());
  def.distances.push_back({3, 3});
  expectError([&] { world.addGroup(def); }, {"distances[0]", "itself"});
  def = cube(2, 0.05f, Vec3::Zero());
  def.volumes.push_back({{0, 1, 2, 2}});
  expectError([&] { world.addGroup(def); }, {"volumes[0]", "twice"});
  def = cube(2, 0.05f, Vec3::Zero());
  def.shapeMatches[0].stiffness = 1.5f;
  expectError([&] { world.addGroup(def); }, {"shapeMatches[0].stiffness", "1.5"});
  def = cube(2, 0.05f, Vec3::Zero());
  def.attachments.push_back({0, Vec3(kNaN, 0, 0)});
  expectError([&] { world.addGroup(def); }, {"attachments[0].target"});
  def = cube(2, 0.05f, Vec3::Zero());
  def.generals.push_back({{0}, nullptr});
  expectError([&] { world.addGroup(def); }, {"generals[0].evaluate"});
  def = cube(2, 0.05f, Vec3::Zero());
  def.distances.push_back({0, 1, -1.0f, DistanceKind::Equal, -1.0f});
  expectError([&] { world.addGroup(def); }, {"distances[0].compliance", "-1"});
}

TEST_F(BadInput, CoincidentAndDegenerateGeometry) {
  GroupDef def = cube(2, 0.05f, Vec3::Zero());
  def.particles[1].position = def.particles[0].position;
  def.distances.push_back({0, 1});
  expectError([&] { world.addGroup(def); }, {"distances[0]", "coincident particles 0 and 1"});
  GroupDef flat;
  for (int i = 0; i < 4; ++i) {
    ParticleDef p;
    p.position = Vec3(static_cast<float>(i), 0, 0);  // collinear: no volume
    flat.particles.push_back(p);
  }
  flat.volumes.push_back({{0, 1, 2, 3}});
  expectError([&] { world.addGroup(flat); }, {"volumes[0]", "degenerate"});
  GroupDef point;
  ParticleDef p;
  point.particles = {p, p};
  point.shapeMatches.push_back({});
  expectError([&] { world.addGroup(point); }, {"shapeMatches[0]", "coincident"});
}

TEST_F(BadInput, StaleAndUnknownHandles) {
  const GroupHandle temp = world.addGroup(cube(2, 0.05f, Vec3(3, 0, 0)));
  world.removeGroup(temp);
  before = snapshot(world);
  expectError([&] { world.removeGroup(temp); }, {"group handle", "stale"});
  expectError([&] { world.positions(temp); }, {"stale"});
  expectError([&] { world.setPositions(GroupHandle{}, {}); }, {"unknown or stale"});
  expectError([&] { world.removeCollider(ColliderHandle{7, 0}); }, {"collider handle", "7"});
}

TEST_F(BadInput, SetStateWithWrongSizeOrNonFiniteValues) {
  std::vector<Vec3> x(world.positions(good).begin(), world.positions(good).end());
  x[4].z() = kInf;
  expectError([&] { world.setPositions(good, x); }, {"x[4]", "inf"});
  expectError([&] { world.setVelocities(good, std::vector<Vec3>(3, Vec3::Zero())); },
              {"3 velocities", "group of 8"});
  expectError([&] { world.applyImpulse(good, 9, Vec3::Zero()); }, {"particle 9"});
  expectError([&] { world.applyImpulse(good, 0, Vec3(kNaN, 0, 0)); }, {"impulse"});
}

TEST_F(BadInput, BadStepAndColliders) {
  expectError([&] { world.step(0.0f); }, {"dt", "got 0"});
  expectError([&] { world.step(kNaN); }, {"dt"});
  expectError([&] { world.step(1e-9f); }, {"dt", ">= 1e-6 s"});
  expectError([&] { world.addCollider(Collider::sphere(-1.0f, Vec3::Zero())); },
              {"collider.radius", "-1"});
  expectError([&] { world.addCollider(Collider::plane(Vec3::Zero(), 0.0f)); }, {"normal"});
  expectError([&] { world.addCollider(Collider::box(Vec3(1, 0, 1), Pose{})); }, {"halfExtents"});
}

TEST(BadSettings, AreRejected) {
  WorldSettings s;
  s.substeps = 0;
  expectError([&] { ParticleWorld w(s); }, {"substeps", "0"});
  s = WorldSettings{};
  s.gravity.x() = kNaN;
  expectError([&] { ParticleWorld w(s); }, {"gravity"});
}

}  // namespace
}  // namespace chimera::pbd
