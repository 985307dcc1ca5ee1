// HybridWorld::debugDraw through a recording DebugDraw: each flag draws what the world holds, at
// the world's positions (particles at their positions and radii, bounds as the 12 edges of
// bounds(), a box's shape as its 12 edges at its pose, links between the linked particles,
// contacts at the last step's contact points), and a world with none of a thing draws none.
#include "hybrid_fixtures.h"

#include <string>
#include <vector>

namespace chimera::test {
namespace {

struct Recorder final : DebugDraw {
  struct Line {
    Vec3 a, b;
  };
  struct Sphere {
    Vec3 c;
    float r;
  };
  std::vector<Line> lines;
  std::vector<Sphere> spheres;
  std::vector<std::array<Vec3, 3>> triangles;
  std::vector<std::pair<Vec3, std::string>> texts;
  void line(const Vec3& a, const Vec3& b, const DebugColor&) override { lines.push_back({a, b}); }
  void sphere(const Vec3& c, float r, const DebugColor&) override { spheres.push_back({c, r}); }
  void triangle(const Vec3& a, const Vec3& b, const Vec3& c, const DebugColor&) override {
    triangles.push_back({a, b, c});
  }
  void text(const Vec3& at, std::string_view t, const DebugColor&) override {
    texts.push_back({at, std::string(t)});
  }
  std::size_t total() const {
    return lines.size() + spheres.size() + triangles.size() + texts.size();
  }
};

Recorder draw(const HybridWorld& w, std::uint32_t flags) {
  Recorder r;
  w.debugDraw(r, flags);
  return r;
}

// A rigid box, a particle box (distance network: it has links), a rope, a static ground.
struct Scene {
  HybridWorld world;
  BodyId rigid, soft;
  RopeId rope;
  Scene() {
    world.addStaticPlane(Vec3::UnitY(), 0.0f);
    rigid = world.createBody(boxDef(Vec3(0.2f, 0.1f, 0.3f), 1.0f, Vec3(-1, 0.1f, 0)));
    BodyDef d = boxDef(Vec3::Constant(0.15f), 1.0f, Vec3(1, 0.15f, 0), Representation::Particles);
    d.cluster.model = bridge::ClusterModel::DistanceNetwork;
    soft = world.createBody(d);
    RopeDef r;
    for (int i = 0; i < 6; ++i) r.points.push_back(Vec3(0.1f * i, 2.0f, 1.0f));
    rope = world.createRope(r);
  }
};

TEST(DebugDraw, ParticlesAreTheWorldsParticleSpheres) {
  Scene s;
  simulate(s.world, 5);
  const Recorder r = draw(s.world, kDrawParticles);
  const std::span<const Vec3> x = s.world.particlePositions(s.soft);
  const std::span<const Vec3> rope = s.world.ropePositions(s.rope);
  ASSERT_EQ(r.spheres.size(), x.size() + rope.size());
  EXPECT_EQ(r.lines.size() + r.triangles.size() + r.texts.size(), 0u);
  const std::span<const float> radii = s.world.particleWorld().radii(s.world.particleGroup(s.soft));
  for (std::size_t k = 0; k < x.size(); ++k) {
    EXPECT_EQ(r.spheres[k].c, x[k]);
    EXPECT_EQ(r.spheres[k].r, radii[k]);
  }
  for (std::size_t k = 0; k < rope.size(); ++k) EXPECT_EQ(r.spheres[x.size() + k].c, rope[k]);
}

TEST(DebugDraw, LinksJoinLinkedParticles) {
  Scene s;
  const Recorder r = draw(s.world, kDrawLinks);
  const auto tmpl = s.world.clusterTemplate(s.soft);
  ASSERT_FALSE(tmpl->links.empty());
  // The cluster's links plus the rope's 5.
  ASSERT_EQ(r.lines.size(), tmpl->links.size() + 5);
  const std::span<const Vec3> x = s.world.particlePositions(s.soft);
  for (std::size_t k = 0; k < tmpl->links.size(); ++k) {
    EXPECT_EQ(r.lines[k].a, x[tmpl->links[k].a]);
    EXPECT_EQ(r.lines[k].b, x[tmpl->links[k].b]);
  }
}

TEST(DebugDraw, AabbsAreTwelveEdgesOfEachBodysBounds) {
  Scene s;
  const Recorder r = draw(s.world, kDrawAabbs);
  ASSERT_EQ(r.lines.size(), 24u);  // two bodies
  for (std::size_t k = 0; k < 2; ++k) {
    const Aabb b = s.world.bounds(k == 0 ? s.rigid : s.soft);
    for (std::size_t e = 12 * k; e < 12 * (k + 1); ++e)
      for (const Vec3& p : {r.lines[e].a, r.lines[e].b}) {
        // Every endpoint is a corner: each coordinate is the min or the max.
        for (int axis = 0; axis < 3; ++axis)
          EXPECT_TRUE(p[axis] == b.min[axis] || p[axis] == b.max[axis]);
      }
  }
}

// The rigid box's 12 edges lie on its surface: each endpoint is a corner of the box at its pose
// (to float rounding of the rotation, 1e-6 m); the particle box too, at its fitted pose.
TEST(DebugDraw, ShapesAreDrawnAtTheBodysPoseInBothRepresentations) {
  Scene s;
  simulate(s.world, 3);
  const Recorder r = draw(s.world, kDrawShapes);
  // Two boxes (12 lines each); the ground plane is Bullet's (4 lines of its drawPlane).
  ASSERT_GE(r.lines.size(), 24u);
  for (std::size_t k = 0; k < 2; ++k) {
    const BodyId id = k == 0 ? s.rigid : s.soft;
    const Pose pose = s.world.transform(id);
    const Vec3 half = k == 0 ? Vec3(0.2f, 0.1f, 0.3f) : Vec3::Constant(0.15f);
    for (std::size_t e = 12 * k; e < 12 * (k + 1); ++e)
      for (const Vec3& p : {r.lines[e].a, r.lines[e].b}) {
        const Vec3 local = pose.orientation.inverse() * (p - pose.position);
        EXPECT_NEAR(local.cwiseAbs().x(), half.x(), 1e-5f);
        EXPECT_NEAR(local.cwiseAbs().y(), half.y(), 1e-5f);
        EXPECT_NEAR(local.cwiseAbs().z(), half.z(), 1e-5f);
      }
  }
}

// Contacts: one point, a normal and an impulse line, and the impulse as text per touching pair
// of the last step, at the events' points.
TEST(DebugDraw, ContactsAreTheLastStepsContacts) {
  Scene s;
  const HybridStepReport& rep = s.world.step();
  std::vector<ContactEvent> touching;
  for (const ContactEvent& e : rep.contacts)
    if (e.phase != ContactPhase::End) touching.push_back(e);
  ASSERT_GE(touching.size(), 2u);  // both boxes on the ground
  const Recorder r = draw(s.world, kDrawContacts);
  ASSERT_EQ(r.spheres.size(), touching.size());
  ASSERT_EQ(r.lines.size(), 2 * touching.size());
  ASSERT_EQ(r.texts.size(), touching.size());
  for (std::size_t k = 0; k < touching.size(); ++k) {
    EXPECT_EQ(r.spheres[k].c, touching[k].point);
    EXPECT_EQ(r.lines[2 * k].a, touching[k].point);
    EXPECT_NEAR((r.lines[2 * k].b - touching[k].point).dot(touching[k].normal), 0.1f, 1e-6f);
  }
}

TEST(DebugDraw, RegionsOfInterestAndProxiesAndJoints) {
  Scene s;
  const std::array<Aabb, 1> boxes{Aabb{Vec3(-1, 0, -1), Vec3(1, 1, 1)}};
  const std::array<Vec3, 2> centres{Vec3(0, 1, 0), Vec3(2, 1, 0)};
  const std::array<float, 2> radii{0.5f, 0.25f};
  s.world.setRegionsOfInterest(boxes, centres, radii);
  const Recorder roi = draw(s.world, kDrawRegionOfInterest);
  EXPECT_EQ(roi.lines.size(), 12u);
  ASSERT_EQ(roi.spheres.size(), 2u);
  EXPECT_EQ(roi.spheres[1].c, centres[1]);
  EXPECT_EQ(roi.spheres[1].r, radii[1]);
  // No joints exist: the flag draws nothing.
  EXPECT_EQ(draw(s.world, kDrawJoints).total(), 0u);
  // Proxies: the rigid box is far from the particle box (no proxy); pushed next to it, it
  // gets one, drawn as its 12 edges at the proxy's pose.
  EXPECT_EQ(draw(s.world, kDrawProxies).total(), 0u);
  s.world.createBody(boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(1, 0.405f, 0)));  // on the soft box
  simulate(s.world, 3);
  EXPECT_EQ(draw(s.world, kDrawProxies).lines.size(), 12u);
}

// Drawing changes nothing: the state hash and the next steps match an undrawn twin's.
TEST(DebugDraw, DrawingChangesNothing) {
  Scene a, b;
  for (int i = 0; i < 20; ++i) {
    Recorder r;
    a.world.debugDraw(r);
    a.world.step();
    b.world.step();
    ASSERT_EQ(a.world.stateHash(), b.world.stateHash());
  }
}

// A hinge between a body and the world: two anchor spheres at jointState's anchors, the line
// from the body's centre of mass to its anchor, the anchors' line and the axis (3 lines: the
// world end has no body), in both representations.
TEST(DebugDraw, JointsAreDrawnAtTheirAnchors) {
  for (Representation rep : {Representation::Rigid, Representation::Particles}) {
    HybridWorld w;
    const BodyId door = w.createBody(boxDef(Vec3(0.4f, 0.5f, 0.05f), 5.0f, Vec3(0.42f, 1, 0), rep));
    JointDef hinge;
    hinge.kind = JointKind::Hinge;
    hinge.bodyA = door;
    hinge.anchorA = Vec3(-0.42f, 0, 0);
    hinge.anchorB = Vec3(0, 1, 0);
    hinge.axis = Vec3::UnitY();
    const JointId j = w.addJoint(hinge);
    simulate(w, 5);
    const JointState st = w.jointState(j);
    const Recorder r = draw(w, kDrawJoints);
    ASSERT_EQ(r.spheres.size(), 2u);
    EXPECT_EQ(r.spheres[0].c, st.anchorA);
    EXPECT_EQ(r.spheres[1].c, st.anchorB);
    ASSERT_EQ(r.lines.size(), 3u);
    EXPECT_EQ(r.lines[0].a, w.centerOfMass(door));
    EXPECT_EQ(r.lines[0].b, st.anchorA);
    EXPECT_EQ(r.lines[1].a, st.anchorA);
    EXPECT_EQ(r.lines[1].b, st.anchorB);
    EXPECT_NEAR((r.lines[2].b - r.lines[2].a).normalized().dot(st.axisA.normalized()), 1.0f, 1e-5f);
  }
}

}  // namespace
}  // namespace chimera::test
