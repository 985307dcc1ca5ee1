// A render mesh bound to the particles follows them.
#include "bridge_fixtures.h"

#include <numbers>

namespace chimera::bridge::test {
namespace {

std::vector<Vec3> boxCorners(const Vec3& h) {
  std::vector<Vec3> v;
  for (int i = 0; i < 8; ++i)
    v.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  return v;
}

// Rigid motion: skinned vertices are exactly c + R v_rest (<= 1e-5 m: float rounding).
TEST(Skinning, RigidMotionMovesVerticesRigidly) {
  const ShapeDesc box = ShapeDesc::box(Vec3(0.5f, 0.3f, 0.2f));
  const RigidState s = movingBody(box, 1.0f);
  const auto t = buildClusterTemplate(box, s.massProperties(), settingsFor(0.05f));
  const auto verts = boxCorners(Vec3(0.5f, 0.3f, 0.2f));
  const SkinBinding b = bindSkin(*t, verts);
  const Particles p = particlesOf(rigidToCluster(*t, s));
  FitOptions o;
  o.warmStart = s.orientation;
  const ClusterFit f = fitCluster(*t, p.x, o);
  std::vector<Vec3> out(verts.size());
  skinVertices(b, p.x, f.pose.orientation, out);
  for (std::size_t i = 0; i < verts.size(); ++i)
    EXPECT_LE((out[i] - (s.position + s.orientation * verts[i])).norm(), 1e-5f);
}

// Deformation: push every particle with x > 0 by d along x (rotation kept); a corner vertex at
// x = +0.5 whose influences all have x > 0 moves by exactly d (weights sum to 1), one at
// x = -0.5 does not move (1e-6 m).
TEST(Skinning, VerticesFollowTheirParticles) {
  const ShapeDesc box = ShapeDesc::box(Vec3(0.5f, 0.3f, 0.2f));
  const auto t =
      buildClusterTemplate(box, {1.0f, bulletLocalInertia(box, 1.0f)}, settingsFor(0.05f));
  const auto verts = boxCorners(Vec3(0.5f, 0.3f, 0.2f));
  const SkinBinding b = bindSkin(*t, verts);
  std::vector<Vec3> x(t->restOffsets);
  const Vec3 d(0.1f, 0.0f, 0.0f);
  for (Vec3& xi : x)
    if (xi.x() > 0) xi += d;
  std::vector<Vec3> out(verts.size());
  skinVertices(b, x, Quat::Identity(), out);
  for (std::size_t i = 0; i < verts.size(); ++i) {
    const Vec3 expect = verts[i] + (verts[i].x() > 0 ? d : Vec3::Zero());
    EXPECT_LE((out[i] - expect).norm(), 1e-6f);
  }
}

// The top face of a box of half extents h as a grid of n x n quads (two triangles each).
struct Grid {
  std::vector<Vec3> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
};
Grid topFace(const Vec3& h, int n) {
  Grid g;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i)
      g.vertices.emplace_back(-h.x() + 2 * h.x() * float(i) / float(n), h.y(),
                              -h.z() + 2 * h.z() * float(j) / float(n));
  const auto at = [&](int i, int j) { return std::uint32_t(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      g.triangles.push_back({at(i, j), at(i, j + 1), at(i + 1, j + 1)});
      g.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i + 1, j)});
    }
  return g;
}

float maxEdgeRatio(const Grid& rest, std::span<const std::array<std::uint32_t, 3>> triangles,
                   std::span<const Vec3> x) {
  float ratio = 0.0f;
  for (const auto& t : triangles)
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t a = t[e], b = t[(e + 1) % 3];
      ratio = std::max(ratio, (x[a] - x[b]).norm() / (rest.vertices[a] - rest.vertices[b]).norm());
    }
  return ratio;
}

// Fracture: a breakable box cluster torn in two along x = 0 (every link crossing it broken),
// the +x half carried 1 m away and turned by 90 degrees. Cut along the broken links, the mesh
// has two components, keeps no triangle across the cut, and each half's vertices move exactly
// rigidly with it (1e-5 m: float rounding), so every kept edge keeps its rest length, far below
// the 1.5x bound. The uncut binding stretches edges across the gap (the bound can fail).
TEST(Skinning, AMeshCutAlongBrokenLinksFollowsEachFragment) {
  const Vec3 half(0.4f, 0.2f, 0.2f);
  const ShapeDesc box = ShapeDesc::box(half);
  ClusterSettings cs = settingsFor(0.05f, ClusterModel::DistanceNetwork);
  cs.breakable = true;
  cs.breakStrain = 0.04f;
  const auto t = buildClusterTemplate(box, {1.0f, bulletLocalInertia(box, 1.0f)}, cs);
  ASSERT_FALSE(t->links.empty());
  std::vector<std::uint32_t> broken;
  for (std::uint32_t l = 0; l < t->links.size(); ++l)
    if ((t->restOffsets[t->links[l].a].x() > 0) != (t->restOffsets[t->links[l].b].x() > 0))
      broken.push_back(l);
  ASSERT_FALSE(broken.empty());
  const std::vector<std::uint32_t> comp = linkComponents(*t, broken);
  EXPECT_EQ(*std::max_element(comp.begin(), comp.end()), 1u) << "two components";
  EXPECT_EQ(comp[0], 0u) << "numbered from the smallest particle index";

  const Quat turn(
      Eigen::AngleAxisf(0.5f * std::numbers::pi_v<float>, Vec3(0.3f, 1, 0).normalized()));
  const Vec3 shift(1.0f, 0.3f, -0.2f);
  auto moved = [&](const Vec3& r) { return r.x() > 0 ? Vec3(shift + turn * r) : r; };
  std::vector<Vec3> x;
  for (const Vec3& r : t->restOffsets) x.push_back(moved(r));

  const Grid mesh = topFace(half, 8);
  const SkinBinding cut = bindSkinCut(*t, mesh.vertices, broken);
  const auto kept = cutTriangles(*t, cut, broken, mesh.triangles);
  EXPECT_LT(kept.size(), mesh.triangles.size()) << "triangles across the cut are dropped";
  EXPECT_GT(kept.size(), mesh.triangles.size() / 2);
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
    for (int j = 0; j < 4; ++j)
      if (cut.weights[v][j] > 0) {
        EXPECT_EQ(comp[cut.particles[v][j]], cut.components[v]);
      }

  std::vector<Quat> rotations(2, Quat::Identity());
  componentRotations(*t, comp, x, rotations);
  EXPECT_LE(Eigen::AngleAxisf(rotations[1] * turn.inverse()).angle(), 1e-4f);
  EXPECT_LE(Eigen::AngleAxisf(rotations[0]).angle(), 1e-4f);
  std::vector<Vec3> out(mesh.vertices.size());
  skinVerticesCut(*t, cut, x, rotations, out);
  for (std::size_t v = 0; v < out.size(); ++v) {
    const Vec3 expect =
        cut.components[v] == comp[0] ? mesh.vertices[v] : Vec3(shift + turn * mesh.vertices[v]);
    EXPECT_LE((out[v] - expect).norm(), 1e-5f) << v;
  }
  EXPECT_LE(maxEdgeRatio(mesh, kept, out), 1.0f + 1e-4f);

  const SkinBinding whole = bindSkin(*t, mesh.vertices);
  skinVertices(whole, x, Quat::Identity(), out);
  EXPECT_GT(maxEdgeRatio(mesh, mesh.triangles, out), 1.5f);
}

TEST(Skinning, ComponentsWithoutLinksAndBadInput) {
  const ShapeDesc box = ShapeDesc::box(Vec3(0.3f, 0.2f, 0.2f));
  const auto t = buildClusterTemplate(box, {1.0f, bulletLocalInertia(box, 1.0f)}, settingsFor());
  ASSERT_TRUE(t->links.empty());
  const std::vector<std::uint32_t> comp = linkComponents(*t, {});
  EXPECT_EQ(std::count(comp.begin(), comp.end(), 0u), std::ptrdiff_t(t->size()));
  const std::uint32_t bad[] = {0};
  EXPECT_THROW(linkComponents(*t, bad), Error);
  const Vec3 v[] = {Vec3::Zero()};
  EXPECT_THROW(bindSkinCut(*t, v, bad), Error);
  std::vector<Quat> one(1);
  std::vector<Vec3> x(t->size() - 1);
  EXPECT_THROW(componentRotations(*t, comp, x, one), Error);
  const SkinBinding b = bindSkinCut(*t, v, {});
  std::vector<Vec3> out(1);
  EXPECT_THROW(skinVerticesCut(*t, b, x, one, out), Error) << "one position short";
}

}  // namespace
}  // namespace chimera::bridge::test
