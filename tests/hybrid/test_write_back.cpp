// Stage 5 (write back): which bodies take their proxy's end pose.
#include "hybrid_fixtures.h"

namespace chimera::test {
namespace {

// A free 2 kg box in mid-air is nudged sideways by a 0.5 kg cluster; its twin, in a world
// without the cluster, falls identically until the contact. Returns, at the first step where the
// nudged box's velocity leaves its twin's, the velocity change dv and the position change dx.
struct Nudge {
  Vec3 dv = Vec3::Zero(), dx = Vec3::Zero();
};
Nudge firstNudge(const HybridSettings& s) {
  HybridWorld w(s), twin(s);
  const BodyDef boxD = boxDef(Vec3::Constant(0.25f), 2.0f, Vec3(0, 10, 0));
  const BodyId box = w.createBody(boxD);
  const BodyId boxTwin = twin.createBody(boxD);
  BodyDef cluster =
      boxDef(Vec3::Constant(0.15f), 0.5f, Vec3(-0.5f, 10, 0), Representation::Particles);
  cluster.linearVelocity = Vec3(1.0f, 0, 0);
  w.createBody(cluster);
  for (int i = 0; i < 60; ++i) {
    w.step();
    twin.step();
    Nudge n{w.linearVelocity(box) - twin.linearVelocity(boxTwin),
            w.centerOfMass(box) - twin.centerOfMass(boxTwin)};
    if (!n.dv.isZero(0.0f)) return n;
    EXPECT_TRUE(n.dx.isZero(0.0f)) << "step " << i;
  }
  ADD_FAILURE() << "the cluster never reached the box";
  return {};
}

// A body Bullet does not hold up takes its proxy's end pose at every write-back, a gentle nudge
// (here between 0.2 |g| dt and 2 |g| dt, 3.3 to 33 cm/s, what the release before this one kept
// Bullet's pose for) as much as an impact: the next step's proxy starts where the particles left
// it, so a resting contact does not reopen with an overlap. The box is displaced along dv by at
// most |dv| dt (the proxy moves with its changed velocity for at most the whole step; 2 % for
// rounding and the position-level part of the contact).
TEST(WriteBack, FreeBodyTakesTheProxysEndPoseEvenForAGentleNudge) {
  HybridSettings s;
  const float g = s.gravity.norm();
  const Nudge soft = firstNudge(s);
  ASSERT_GT(soft.dv.norm(), 0.2f * g * s.fixedDt);
  ASSERT_LT(soft.dv.norm(), 2.0f * g * s.fixedDt);
  EXPECT_GT(soft.dx.dot(soft.dv), 0.0f);
  EXPECT_LE(soft.dx.norm(), 1.02f * soft.dv.norm() * s.fixedDt);
}

}  // namespace
}  // namespace chimera::test
