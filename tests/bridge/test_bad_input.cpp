// Degenerate input gives a clear chimera::Error naming the field, never NaN.
#include "bridge_fixtures.h"

#include <limits>

namespace chimera::bridge::test {
namespace {

const float kNaN = std::numeric_limits<float>::quiet_NaN();

// Runs f and returns the chimera::Error message ("" if nothing was thrown).
template <class F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const chimera::Error& e) {
    return e.what();
  }
  return "";
}

std::shared_ptr<const ClusterTemplate> cube() {
  const ShapeDesc c = ShapeDesc::box(Vec3::Constant(0.2f));
  return buildClusterTemplate(c, {1.0f, bulletLocalInertia(c, 1.0f)}, settingsFor(0.05f));
}

TEST(BadInput, EmptyAndOneParticleClusters) {
  const auto t = cube();
  EXPECT_NE(errorOf([&] { clusterToRigid(*t, {}, {}); }).find("positions has 0"),
            std::string::npos);
  ClusterTemplate one;
  one.restOffsets = {Vec3::Zero()};
  one.masses = {1.0f};
  const std::vector<Vec3> x(1, Vec3::Zero());
  EXPECT_NE(errorOf([&] { clusterToRigid(one, x, x); }).find("1 particle"), std::string::npos);
  ClusterTemplate none;
  EXPECT_NE(errorOf([&] { splitFragments(none, {}, {}, {}); }), "");
}

TEST(BadInput, CoplanarAndCollinearGeometry) {
  // A flat hull has no volume.
  const ShapeDesc flat = ShapeDesc::convexHull({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}});
  EXPECT_NE(errorOf([&] { validate(flat); }).find("coplanar"), std::string::npos);
  const ShapeDesc line = ShapeDesc::convexHull({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}});
  EXPECT_NE(errorOf([&] {
              buildClusterTemplate(line, {1.0f, Vec3(1, 1, 1)});
            }).find("collinear"),
            std::string::npos);
  // A cluster crushed flat cannot keep its dent, but can snap back (robust extraction: finite).
  const auto t = cube();
  std::vector<Vec3> x, v(t->size(), Vec3(0, 0, 1));
  for (const Vec3& r : t->restOffsets) x.push_back(Vec3(r.x(), 0.0f, r.z()));
  EXPECT_NE(errorOf([&] { keepDent(*t, x, v); }).find("coplanar"), std::string::npos);
  const RigidConversion c = clusterToRigid(*t, x, v);
  EXPECT_TRUE(c.state.orientation.coeffs().allFinite());
  EXPECT_TRUE(c.state.angularVelocity.allFinite());
  // Collinear: every particle on the x axis.
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = Vec3(t->restOffsets[i].x(), 0, 0);
  const RigidConversion l = clusterToRigid(*t, x, v);
  EXPECT_TRUE(l.state.orientation.coeffs().allFinite());
  EXPECT_TRUE(std::isfinite(l.report.kineticEnergyAfter));
}

TEST(BadInput, ZeroOrNegativeMass) {
  const ShapeDesc box = ShapeDesc::box(Vec3::Constant(0.2f));
  const std::string m = errorOf([&] { buildClusterTemplate(box, {0.0f, Vec3(1, 1, 1)}); });
  EXPECT_NE(m.find("mass"), std::string::npos) << m;
  EXPECT_NE(m.find("0"), std::string::npos) << m;
  RigidState s;
  s.mass = -1.0f;
  EXPECT_NE(errorOf([&] { rigidToCluster(*cube(), s); }).find("RigidState.mass"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { bulletLocalInertia(box, 0.0f); }), "");
}

TEST(BadInput, NaNAnywhere) {
  const auto t = cube();
  RigidState s;
  s.inertia = t->massProperties.inertia;
  s.mass = 1.0f;
  s.position.y() = kNaN;
  EXPECT_NE(errorOf([&] { rigidToCluster(*t, s); }).find("RigidState.position"), std::string::npos);
  s.position.y() = 0;
  s.angularVelocity.x() = kNaN;
  EXPECT_NE(errorOf([&] { rigidToCluster(*t, s); }).find("angularVelocity"), std::string::npos);
  std::vector<Vec3> x(t->restOffsets), v(t->size(), Vec3::Zero());
  x[3].z() = kNaN;
  EXPECT_NE(errorOf([&] { clusterToRigid(*t, x, v); }).find("positions[3]"), std::string::npos);
  ShapeDesc sphere = ShapeDesc::sphere(kNaN);
  EXPECT_NE(errorOf([&] { validate(sphere); }).find("radius"), std::string::npos);
  ClusterSettings st;
  st.particleRadius = kNaN;
  EXPECT_NE(errorOf([&] {
              buildClusterTemplate(ShapeDesc::sphere(1.0f), {1.0f, Vec3(1, 1, 1)}, st);
            }).find("particleRadius"),
            std::string::npos);
  MassProperties mp{1.0f, Vec3(1.0f, kNaN, 1.0f)};
  EXPECT_NE(errorOf([&] { validate(mp); }).find("inertia[1]"), std::string::npos);
}

TEST(BadInput, ShapeTooSmallForTheParticleRadius) {
  const ShapeDesc tiny = ShapeDesc::sphere(0.01f);
  const std::string m = errorOf([&] {
    buildClusterTemplate(tiny, {1.0f, bulletLocalInertia(tiny, 1.0f)}, settingsFor(0.05f));
  });
  EXPECT_NE(m.find("smaller than one particle"), std::string::npos) << m;
  // Too many particles is also reported, with the numbers.
  ClusterSettings st = settingsFor(0.001f);
  st.maxParticles = 1000;
  const ShapeDesc big = ShapeDesc::box(Vec3::Constant(1.0f));
  EXPECT_NE(errorOf([&] {
              buildClusterTemplate(big, {1.0f, bulletLocalInertia(big, 1.0f)}, st);
            }).find("maxParticles"),
            std::string::npos);
}

TEST(BadInput, InertiaViolatingTheTriangleInequality) {
  const std::string m = errorOf([&] {
    buildClusterTemplate(ShapeDesc::box(Vec3::Constant(0.3f)), {1.0f, Vec3(1.0f, 0.1f, 0.1f)});
  });
  EXPECT_NE(m.find("triangle inequality"), std::string::npos) << m;
}

TEST(BadInput, MalformedShapes) {
  EXPECT_NE(errorOf([&] { validate(ShapeDesc::capsule(0.2f, 0.3f, 3)); }).find("axis"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { validate(ShapeDesc::compound({})); }).find("children"),
            std::string::npos);
  ShapeDesc mesh = boxMesh(Vec3::Constant(0.3f));
  mesh.triangles[2][1] = 99;
  EXPECT_NE(errorOf([&] { validate(mesh); }).find("out of range"), std::string::npos);
  ShapeDesc inside = boxMesh(Vec3::Constant(0.3f));
  for (auto& tri : inside.triangles) std::swap(tri[1], tri[2]);  // inward facing
  EXPECT_NE(errorOf([&] { validate(inside); }).find("counter-clockwise"), std::string::npos);
}

}  // namespace
}  // namespace chimera::bridge::test
