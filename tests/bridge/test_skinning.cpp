// A render mesh bound to the particles follows them.
#include "bridge_fixtures.h"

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

}  // namespace
}  // namespace chimera::bridge::test
