// Ropes pinned at both ends: two proxy attachments of one group (pbd::attachToProxy).
#include "hybrid_fixtures.h"

#include <type_traits>
#include <utility>

namespace chimera::test {
namespace {

// attachToProxy used to return an index no call accepted; it returns nothing now.
static_assert(std::is_void_v<decltype(std::declval<pbd::ParticleWorld&>().attachToProxy(
                  pbd::GroupHandle{}, 0u, pbd::ProxyHandle{}, Vec3::Zero()))>);

// A rope hung between two heavy boxes resting on the ground sags, and each end stays at its
// pin, 5 cm off a box's face (clear of the 2 cm particle radius, so no contact fights the pin):
// within 1 mm (compliance 0; one iteration per sub-step leaves a small residual under the
// rope's weight, and the resting boxes barely move).
TEST(Ropes, RopePinnedAtBothEndsKeepsEachEndAtItsPin) {
  HybridSettings s;
  HybridWorld w(s);
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  const BodyId a = w.createBody(boxDef(Vec3::Constant(0.25f), 50.0f, Vec3(-1, 0.25f, 0)));
  const BodyId b = w.createBody(boxDef(Vec3::Constant(0.25f), 50.0f, Vec3(1, 0.25f, 0)));
  RopeDef r;
  // Longer than the 1.4 m span: a parabola sagging 0.2 m.
  for (int i = 0; i <= 20; ++i) {
    const float u = -1.0f + 0.1f * float(i);
    r.points.push_back(Vec3(0.7f * u, 0.5f - 0.2f * (1.0f - u * u), 0));
  }
  r.mass = 0.05f;
  r.startBody = a;
  r.startLocal = Vec3(0.3f, 0.25f, 0);
  r.endBody = b;
  r.endLocal = Vec3(-0.3f, 0.25f, 0);
  const RopeId rope = w.createRope(r);
  simulate(w, 120);
  const std::span<const Vec3> x = w.ropePositions(rope);
  const Pose ta = w.transform(a), tb = w.transform(b);
  EXPECT_LT((x.front() - (ta.position + ta.orientation * r.startLocal)).norm(), 1e-3f);
  EXPECT_LT((x.back() - (tb.position + tb.orientation * r.endLocal)).norm(), 1e-3f);
  // It sags: the middle hangs below the pins.
  EXPECT_LT(x[x.size() / 2].y(), 0.5f - 0.1f);
}

}  // namespace
}  // namespace chimera::test
