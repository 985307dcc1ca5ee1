// Triangle-mesh colliders (static level geometry): distances against a box built of triangles,
// a cluster resting on a terrain grid, and bad meshes.
#include <gtest/gtest.h>

#include <cmath>

#include "pbd_fixtures.h"

namespace chimera::pbd {
namespace {

// The cube [-1, 1]^3 as 12 outward-wound triangles.
std::shared_ptr<const TriangleMeshShape> cubeMesh() {
  std::vector<Vec3> v;
  for (int i = 0; i < 8; ++i) v.emplace_back(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1);
  const std::vector<std::array<std::uint32_t, 3>> t = {
      {0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6},   // z = -1, z = +1
      {0, 1, 4}, {1, 5, 4}, {2, 6, 3}, {3, 6, 7},   // y = -1, y = +1
      {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};  // x = -1, x = +1
  return TriangleMeshShape::create(v, t);
}

TEST(TriangleMesh, DistancesMatchABoxNearItsSurface) {
  const Collider mesh = Collider::triangleMesh(cubeMesh(), Pose{});
  const Collider box = Collider::box(Vec3::Ones(), Pose{});
  for (const Vec3& p : {Vec3(0.2f, 1.3f, -0.4f), Vec3(1.5f, 1.5f, 0), Vec3(0.1f, -0.9f, 0.2f),
                        Vec3(-1.2f, 0.3f, 0.3f), Vec3(0.5f, 0.5f, 0.95f)}) {
    const SurfacePoint a = closestSurface(mesh, p), b = closestSurface(box, p);
    EXPECT_NEAR(a.distance, b.distance, 1e-5f) << p.transpose();
    EXPECT_TRUE(a.normal.isApprox(b.normal, 1e-4f)) << p.transpose();
  }
  // Beyond the search radius: nothing.
  EXPECT_TRUE(std::isinf(closestSurface(mesh, Pose{}, Vec3(0, 5, 0), 1.0f).distance));
}

TEST(TriangleMesh, ClusterRestsOnATerrainGrid) {
  // A 20 x 20 grid, 0.2 m cells (800 triangles), gently sloped in z: height 0.05 z.
  std::vector<Vec3> v;
  std::vector<std::array<std::uint32_t, 3>> t;
  const int n = 21;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const float xx = -2.0f + 0.2f * i, zz = -2.0f + 0.2f * j;
      v.emplace_back(xx, 0.05f * zz, zz);
    }
  for (int i = 0; i + 1 < n; ++i)
    for (int j = 0; j + 1 < n; ++j) {
      const std::uint32_t a = i * n + j, b = (i + 1) * n + j, c = i * n + j + 1,
                          d = (i + 1) * n + j + 1;
      t.push_back({a, c, b});  // counter-clockwise seen from +y
      t.push_back({b, c, d});
    }
  ParticleWorld world;
  world.addCollider(
      Collider::triangleMesh(TriangleMeshShape::create(v, t), Pose{}, Material{0.8f, 0.8f, 0}));
  GroupDef def = test::cube(3, 0.05f, Vec3(0.33f, 0.6f, 0.0f), 1.0f);
  def.material = Material{0.8f, 0.8f, 0};
  const GroupHandle g = world.addGroup(def);
  for (int s = 0; s < 120; ++s) world.step(1.0f / 60.0f);
  // Resting on a 2.9 degree slope (mu 0.8 holds it): bottom particles one radius above the
  // surface, so the centre is 0.15 m above it along the normal (2 mm for the tilt and the
  // resting penetration).
  const Vec3 c = world.centerOfMass(g);
  const float surface = 0.05f * c.z();
  EXPECT_NEAR((c.y() - surface) * std::cos(std::atan(0.05f)), 0.15f, 2e-3f);
  EXPECT_LT(world.linearMomentum(g).norm(), 1e-2f);
}

TEST(TriangleMesh, BadMeshesAreRejected) {
  EXPECT_THROW(TriangleMeshShape::create({}, {}), Error);
  EXPECT_THROW(TriangleMeshShape::create({Vec3::Zero(), Vec3::UnitX(), Vec3::UnitY()}, {{0, 1, 3}}),
               Error);
  EXPECT_THROW(TriangleMeshShape::create({Vec3::Zero(), Vec3::UnitX(), Vec3(2, 0, 0)}, {{0, 1, 2}}),
               Error);  // collinear: no area
  EXPECT_THROW(
      TriangleMeshShape::create({Vec3(NAN, 0, 0), Vec3::UnitX(), Vec3::UnitY()}, {{0, 1, 2}}),
      Error);
  ParticleWorld world;
  Collider c;
  c.type = ColliderType::TriangleMesh;  // no mesh
  EXPECT_THROW(world.addCollider(c), Error);
}

}  // namespace
}  // namespace chimera::pbd
