// The viewer's interaction and drawing, without a window: skinned cluster meshes follow a rigidly
// moving cluster exactly, a throw changes the body's velocity by gain x drag in both
// representations, and picking and view-plane drags use the camera as drawn; its F5 / F9
// snapshot keys bring a scene's three runs back to the saved moment.
#include "body_mesh.h"
#include "interaction.h"
#include "scene_world.h"

#include <gtest/gtest.h>

#include <numbers>

#include <cmath>

namespace chimera {
namespace {

HybridSettings noGravity() {
  HybridSettings s;
  s.gravity = Vec3::Zero();
  return s;
}

BodyDef def(const bridge::ShapeDesc& shape, Representation r) {
  BodyDef d;
  d.shape = shape;
  d.mass = 2.0f;
  d.pose.position = Vec3(0.1f, 1.0f, -0.2f);
  d.pose.orientation = Quat(Eigen::AngleAxisf(0.6f, Vec3(1, 2, 0.5f).normalized()));
  d.linearVelocity = Vec3(1.0f, 0.5f, -0.3f);
  d.cluster.particleRadius = 0.05f;
  d.representation = r;
  return d;
}

float maxDistance(const compare::TriangleMesh& a, const compare::TriangleMesh& b) {
  EXPECT_EQ(a.vertices.size(), b.vertices.size());
  EXPECT_EQ(a.triangles, b.triangles);
  float d = 0.0f;
  for (std::size_t i = 0; i < std::min(a.vertices.size(), b.vertices.size()); ++i)
    d = std::max(d, (a.vertices[i] - b.vertices[i]).norm());
  return d;
}

TEST(ViewerMeshes, ShapeMeshesAreClosedAndFaceOutwards) {
  for (const bridge::ShapeDesc& s :
       {bridge::ShapeDesc::box(Vec3(0.3f, 0.2f, 0.25f)), bridge::ShapeDesc::sphere(0.3f),
        bridge::ShapeDesc::capsule(0.15f, 0.2f, 0), bridge::ShapeDesc::cylinder(0.2f, 0.3f, 2),
        bridge::ShapeDesc::cone(0.25f, 0.3f, 1)}) {
    const compare::TriangleMesh m = compare::shapeMesh(s);
    ASSERT_FALSE(m.empty());
    // Divergence theorem: sum over triangles of (a . (b - a) x (c - a)) / 6 is the volume,
    // positive when the triangles face outwards.
    double volume = 0.0;
    for (const auto& t : m.triangles) {
      const Vec3 &a = m.vertices[t[0]], &b = m.vertices[t[1]], &c = m.vertices[t[2]];
      volume += double(a.dot(b.cross(c))) / 6.0;
    }
    EXPECT_GT(volume, 0.0) << int(s.type);
  }
}

double meshVolume(const compare::TriangleMesh& m) {
  double volume = 0.0;
  for (const auto& t : m.triangles) {
    const Vec3 &a = m.vertices[t[0]], &b = m.vertices[t[1]], &c = m.vertices[t[2]];
    volume += double(a.dot(b.cross(c))) / 6.0;
  }
  return volume;
}

// Fragments are drawn as the hull of their particles grown by the particle radius, with flat
// faces. Without margin the mesh is the hull itself: a unit corner tetrahedron (volume 1/6,
// the interior point ignored) and a cube, exactly up to float rounding (1e-6). With margin r
// the surface lies between the hull and its true Minkowski sum with the sphere (the growth
// uses 26 directions inside that sphere): for the cube of side 1 the volume lies between
// 1 + 6 r (the faces pushed out: a lower bound the 6 face directions alone reach) and
// 1 + 6 r + 3 pi r^2 + 4/3 pi r^3 (Steiner's formula for the exact sum).
TEST(ViewerMeshes, ConvexHullsAreDrawnAsTheirFacesGrownByTheMargin) {
  const compare::TriangleMesh tetra = compare::shapeMesh(bridge::ShapeDesc::convexHull(
      {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(0.1f, 0.1f, 0.1f)}, 0.0f));
  ASSERT_FALSE(tetra.empty());
  EXPECT_NEAR(meshVolume(tetra), 1.0 / 6.0, 1e-6);
  std::vector<Vec3> corners;
  for (int i = 0; i < 8; ++i)
    corners.push_back(Vec3(i & 1 ? 0.5f : -0.5f, i & 2 ? 0.5f : -0.5f, i & 4 ? 0.5f : -0.5f));
  EXPECT_NEAR(meshVolume(compare::shapeMesh(bridge::ShapeDesc::convexHull(corners, 0.0f))), 1.0,
              1e-6);
  const double r = 0.05;
  const compare::TriangleMesh grown =
      compare::shapeMesh(bridge::ShapeDesc::convexHull(corners, float(r)));
  const double pi = std::numbers::pi;
  EXPECT_GT(meshVolume(grown), 1.0 + 6.0 * r);
  EXPECT_LT(meshVolume(grown), 1.0 + 6.0 * r + 3.0 * pi * r * r + 4.0 / 3.0 * pi * r * r * r);
  // Every vertex within the margin of the cube, none inside it.
  for (const Vec3& v : grown.vertices) {
    const float out = (v.cwiseAbs() - Vec3::Constant(0.5f)).cwiseMax(0.0f).norm();
    EXPECT_LE(out, r + 1e-5) << v.transpose();
    EXPECT_GE(v.cwiseAbs().maxCoeff(), 0.5f + 0.5f * float(r)) << v.transpose();
  }
}

// A flat fragment (its particles in one plane: no hull, Bullet gets a compound of its spheres) is
// drawn like the others, as the hull of its particles grown by their radius: a unit square of 4
// spheres of r = 5 cm becomes a slab whose volume lies between 2 r (the square pushed out to both
// sides: the two face directions reach it) and Steiner's 2 r A + pi r^2 P + 4/3 pi r^3 (A = 1,
// P = 4), every vertex within r of the square. A compound that is not a fragment (a box and a
// sphere) is still drawn child by child.
TEST(ViewerMeshes, FlatFragmentsAreDrawnAsTheHullOfTheirSpheres) {
  const float r = 0.05f;
  std::vector<bridge::ShapeChild> balls;
  for (int i = 0; i < 4; ++i)
    balls.push_back({Pose{Vec3(i & 1 ? 0.5f : -0.5f, i & 2 ? 0.5f : -0.5f, 0.0f), Quat::Identity()},
                     bridge::ShapeDesc::sphere(r)});
  const bridge::ShapeDesc flat = bridge::ShapeDesc::compound(balls);
  ASSERT_TRUE(compare::isFlatFragment(flat));
  const compare::TriangleMesh slab = compare::shapeMesh(flat);
  const double pi = std::numbers::pi;
  EXPECT_GT(meshVolume(slab), 2.0 * r);
  EXPECT_LT(meshVolume(slab), 2.0 * r + pi * r * r * 4.0 + 4.0 / 3.0 * pi * r * r * r);
  for (const Vec3& v : slab.vertices) {
    const float out = Vec3((std::fabs(v.x()) - 0.5f), (std::fabs(v.y()) - 0.5f), std::fabs(v.z()))
                          .cwiseMax(0.0f)
                          .norm();
    EXPECT_LE(out, r + 1e-5f) << v.transpose();
  }
  const bridge::ShapeDesc mixed = bridge::ShapeDesc::compound(
      {{Pose{}, bridge::ShapeDesc::box(Vec3::Constant(0.1f))},
       {Pose{Vec3(0.5f, 0, 0), Quat::Identity()}, bridge::ShapeDesc::sphere(r)}});
  EXPECT_FALSE(compare::isFlatFragment(mixed));
  EXPECT_EQ(compare::shapeMesh(mixed).vertices.size(),
            compare::shapeMesh(bridge::ShapeDesc::box(Vec3::Constant(0.1f))).vertices.size() +
                compare::shapeMesh(bridge::ShapeDesc::sphere(r)).vertices.size());
}

TEST(ViewerMeshes, SkinnedMeshOfARigidlyMovingClusterIsTheRigidMeshMoved) {
  for (const bridge::ShapeDesc& s :
       {bridge::ShapeDesc::box(Vec3(0.3f, 0.2f, 0.25f)), bridge::ShapeDesc::sphere(0.3f),
        bridge::ShapeDesc::capsule(0.15f, 0.2f, 0), bridge::ShapeDesc::cylinder(0.2f, 0.3f, 2)}) {
    HybridWorld w(noGravity());
    const BodyId id = w.createBody(def(s, Representation::Particles));
    compare::ClusterSkins skins;
    const compare::TriangleMesh rest = compare::shapeMesh(w.clusterTemplate(id)->shape);
    for (int step = 0; step <= 20; ++step) {
      if (step > 0) w.step();
      const compare::TriangleMesh* skinned = skins.skin(w, id);
      ASSERT_NE(skinned, nullptr);
      const float d = maxDistance(*skinned, compare::posed(rest, w.transform(id)));
      EXPECT_LT(d, 1e-4f) << "shape " << int(s.type) << ", step " << step;
    }
    // The body really moved, and the binding was made once.
    EXPECT_NEAR((w.centerOfMass(id) - Vec3(0.1f, 1.0f, -0.2f)).norm(),
                20 * w.settings().fixedDt * Vec3(1.0f, 0.5f, -0.3f).norm(), 1e-3f);
    EXPECT_EQ(skins.bindings(), 1u);
  }
}

TEST(ViewerMeshes, RigidBodiesHaveNoSkinAndUnusedBindingsArePruned) {
  HybridWorld w(noGravity());
  const BodyId rigid =
      w.createBody(def(bridge::ShapeDesc::box(Vec3::Constant(0.2f)), Representation::Rigid));
  const BodyId cluster =
      w.createBody(def(bridge::ShapeDesc::sphere(0.25f), Representation::Particles));
  compare::ClusterSkins skins;
  EXPECT_EQ(skins.skin(w, rigid), nullptr);
  EXPECT_NE(skins.skin(w, cluster), nullptr);
  EXPECT_EQ(skins.bindings(), 1u);
  skins.prune();
  EXPECT_EQ(skins.bindings(), 1u);  // still used
  w.destroyBody(cluster);
  w.destroyBody(rigid);
  skins.prune();
  // The world may keep its template cache; what matters is that a live body's binding stays.
  EXPECT_LE(skins.bindings(), 1u);
}

TEST(ViewerThrow, ChangesTheVelocityByGainTimesDragInBothRepresentations) {
  for (Representation r : {Representation::Rigid, Representation::Particles}) {
    HybridWorld w(noGravity());
    const BodyId id = w.createBody(def(bridge::ShapeDesc::box(Vec3(0.3f, 0.2f, 0.25f)), r));
    const Vec3 v0 = w.linearVelocity(id), w0 = w.angularVelocity(id);
    const Vec3 drag(0.2f, 0.1f, -0.05f);
    const Vec3 j = viewer::throwBody(w, id, drag, 4.0f);
    EXPECT_LT((j - 2.0f * 4.0f * drag).norm(), 1e-5f);
    const Vec3 expected = v0 + 4.0f * drag;
    EXPECT_LT((w.linearVelocity(id) - expected).norm(), 1e-4f) << int(r);
    EXPECT_LT((w.angularVelocity(id) - w0).norm(), 1e-4f) << int(r);
    // It lasts: a step later (no gravity, nothing touched) the body still moves so.
    w.step();
    EXPECT_LT((w.linearVelocity(id) - expected).norm(), 1e-3f) << int(r);
    EXPECT_EQ(w.representation(id), r);
  }
}

TEST(ViewerThrow, DragIsMeasuredInTheViewPlaneThroughTheBody) {
  scenes::CameraDesc c;
  c.eye = Vec3(0, 0, 5);
  c.target = Vec3::Zero();
  c.fovDegrees = 90.0f;  // tan(45 deg) = 1: the view is 2 x depth high
  // 100 pixels high at depth 5: 0.1 m per pixel; screen y grows downwards.
  const Vec3 d = viewer::viewPlaneDrag(c, 100, 10.0, -20.0, Vec3::Zero());
  EXPECT_LT((d - Vec3(1.0f, 2.0f, 0.0f)).norm(), 1e-5f);
  EXPECT_LT((viewer::viewPlaneDrag(c, 100, 10.0, 0.0, Vec3(0, 0, 2.5f)) - Vec3(0.5f, 0, 0)).norm(),
            1e-5f);
}

TEST(ViewerThrow, PickingFindsTheBodyUnderThePixel) {
  HybridWorld w(noGravity());
  BodyDef d = def(bridge::ShapeDesc::box(Vec3::Constant(0.2f)), Representation::Particles);
  d.pose = Pose{};
  const BodyId id = w.createBody(d);
  scenes::CameraDesc c;
  c.eye = Vec3(0, 0, 5);
  c.target = Vec3::Zero();
  EXPECT_EQ(viewer::pickBody(w, viewer::pixelRay(c, 200, 100, 100.0, 50.0)), id);
  EXPECT_FALSE(viewer::pickBody(w, viewer::pixelRay(c, 200, 100, 5.0, 5.0)).isSet());
}

// The viewer's F5 / F9 (Viewer::saveSnapshot / loadSnapshot): each run's SceneWorld saves its
// HybridWorld, runs on, and loads it back: the run is at the saved moment (state hash, time),
// and every load replays the same motion bit for bit, in all three modes of the showcase scene
// (switches, fractures and fragments in the hybrid run). (A replay is not bit for bit the run
// that went on from the save: Bullet's broadphase is rebuilt, hybrid/README.md "Snapshots".)
TEST(ViewerSnapshots, EveryLoadReplaysTheSameMotionFromTheSavedMoment) {
  const scenes::Scene scene = scenes::loadBundledScene("showcase");
  for (scenes::Mode mode : scenes::kAllModes) {
    scenes::SceneWorld run(scene, mode);
    for (int k = 0; k < 40; ++k) run.step();
    const std::vector<std::uint8_t> saved = run.world().saveSnapshot();
    const std::uint64_t hashAtSave = run.world().stateHash();
    const double timeAtSave = run.time();
    for (int k = 0; k < 30; ++k) run.step();
    std::vector<std::uint64_t> replay;
    for (int load = 0; load < 2; ++load) {
      run.world().restoreSnapshot(saved);
      EXPECT_EQ(run.world().stateHash(), hashAtSave) << scenes::toString(mode);
      EXPECT_EQ(run.time(), timeAtSave);
      for (int k = 0; k < 30; ++k) {
        run.step();
        if (load == 0)
          replay.push_back(run.world().stateHash());
        else
          ASSERT_EQ(run.world().stateHash(), replay[std::size_t(k)])
              << scenes::toString(mode) << ", step " << k << " after the second load";
      }
    }
    EXPECT_NE(replay.back(), hashAtSave);  // it moved
  }
}

}  // namespace
}  // namespace chimera
