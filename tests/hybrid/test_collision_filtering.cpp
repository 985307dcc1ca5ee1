// Collision filtering: a pair collides iff (a.layer & b.mask) && (b.layer & a.mask), the same
// for every pair of kinds (static, rigid, particles, rope) and across a switch.
#include "hybrid_fixtures.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

namespace chimera {
namespace {

enum class Kind { Static, Rigid, Particles, Rope };

const char* name(Kind k) {
  switch (k) {
    case Kind::Static:
      return "static";
    case Kind::Rigid:
      return "rigid";
    case Kind::Particles:
      return "particles";
    default:
      return "rope";
  }
}

// Which side's bits exclude the other (or none).
enum class Case { Collide, BottomLayerOutOfTopMask, TopLayerOutOfBottomMask, OnlyEachOther };

constexpr float kSlabTop = 0.5f;  // the bottom slab: half height 0.25, on the ground
constexpr float kTopHalf = 0.2f;

// Drops a top thing (rigid or particle box of half 0.2, or a rope) from 0.2 m above a slab
// (static, rigid or particles) resting on the ground, and returns the lowest point of the top
// thing after 1 s: on the slab (0.5) when the pair collides, on the ground (0) when it does not.
// With `switchMidway` the top body changes representation in mid-air.
float dropOnto(Kind bottom, Kind top, Case c, bool switchMidway = false) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  CollisionFilter fb, ft;
  switch (c) {
    case Case::Collide:
      break;
    case Case::BottomLayerOutOfTopMask:
      fb.layer = 2u;
      ft.mask = ~2u;
      break;
    case Case::TopLayerOutOfBottomMask:
      ft.layer = 4u;
      fb.mask = ~4u;
      break;
    case Case::OnlyEachOther:  // both also keep the ground's layer 1
      fb.layer = 2u;
      fb.mask = 1u | 4u;
      ft.layer = 4u;
      ft.mask = 1u | 2u;
      break;
  }
  const Vec3 slabHalf(1.0f, 0.25f, 1.0f);
  if (bottom == Kind::Static) {
    Pose p;
    p.position = Vec3(0, 0.25f, 0);
    w.addStaticBox(slabHalf, p, {}, fb);
  } else {
    BodyDef d =
        test::boxDef(slabHalf, 5.0f, Vec3(0, 0.25f, 0),
                     bottom == Kind::Rigid ? Representation::Rigid : Representation::Particles);
    d.filter = fb;
    w.createBody(d);
  }
  BodyId body;
  RopeId rope;
  float ropeRadius = 0.03f;
  const float y0 = kSlabTop + 0.2f + kTopHalf;
  if (top == Kind::Rope) {
    RopeDef r;
    for (int i = 0; i <= 8; ++i) r.points.push_back(Vec3(-0.4f + 0.1f * i, y0, 0.0f));
    r.radius = ropeRadius;
    r.mass = 0.05f;
    r.filter = ft;
    rope = w.createRope(r);
  } else {
    BodyDef d =
        test::boxDef(Vec3::Constant(kTopHalf), 1.0f, Vec3(0, y0, 0),
                     top == Kind::Rigid ? Representation::Rigid : Representation::Particles);
    d.filter = ft;
    body = w.createBody(d);
  }
  for (int s = 0; s < 60; ++s) {
    if (switchMidway && s == 6 && body.isSet())
      w.requestSwitch(body, w.representation(body) == Representation::Rigid
                                ? Representation::Particles
                                : Representation::Rigid);
    w.step();
  }
  if (rope.isSet()) {
    float lo = 1e9f;
    for (const Vec3& x : w.ropePositions(rope)) lo = std::min(lo, x.y() - ropeRadius);
    return lo;
  }
  return w.bounds(body).min.y();
}

bool collides(Case c) {
  return c == Case::Collide || c == Case::OnlyEachOther;
}

// Resting on the slab, the lowest point is at 0.5 m, up to Bullet's margin and the particles'
// contact margin and resting overlap (a few mm); fallen through, it rests on the ground at 0,
// with the same few mm. 5 cm tells the two apart with room on both sides.
constexpr float kTell = 0.05f;

TEST(CollisionFiltering, SamePairsCollideForEveryPairOfKinds) {
  for (Kind bottom : {Kind::Static, Kind::Rigid, Kind::Particles})
    for (Kind top : {Kind::Rigid, Kind::Particles, Kind::Rope})
      for (Case c : {Case::Collide, Case::BottomLayerOutOfTopMask, Case::TopLayerOutOfBottomMask,
                     Case::OnlyEachOther}) {
        const float lowest = dropOnto(bottom, top, c);
        const std::string what = std::string(name(top)) + " on " + name(bottom) + ", case " +
                                 std::to_string(int(c)) + ": lowest point " +
                                 std::to_string(lowest);
        if (collides(c)) {
          EXPECT_NEAR(lowest, kSlabTop, kTell) << what;
        } else {
          EXPECT_NEAR(lowest, 0.0f, kTell) << what;
        }
      }
}

// A body keeps its filter across a switch: switched in mid-air, it lands where its filter
// says, in the other representation.
TEST(CollisionFiltering, FilterSurvivesASwitch) {
  for (Kind bottom : {Kind::Static, Kind::Rigid, Kind::Particles})
    for (Kind top : {Kind::Rigid, Kind::Particles})
      for (Case c : {Case::Collide, Case::BottomLayerOutOfTopMask}) {
        const float lowest = dropOnto(bottom, top, c, true);
        const std::string what = std::string(name(top)) + " (switched) on " + name(bottom) +
                                 ", case " + std::to_string(int(c)) + ": " + std::to_string(lowest);
        EXPECT_NEAR(lowest, collides(c) ? kSlabTop : 0.0f, kTell) << what;
      }
}

// ignoreCollision: a body falls through the slab it ignores, for every pair of body kinds and
// across a mid-air switch, while its twin beside it (not ignored) lands on the slab.
TEST(CollisionFiltering, IgnoredBodyPairsDoNotTouchInAnyRepresentation) {
  using R = Representation;
  for (R bottom : {R::Rigid, R::Particles})
    for (R top : {R::Rigid, R::Particles})
      for (bool switchMidway : {false, true}) {
        HybridWorld w;
        w.addStaticPlane(Vec3::UnitY(), 0.0f);
        const BodyId slab =
            w.createBody(test::boxDef(Vec3(1.0f, 0.25f, 1.0f), 5.0f, Vec3(0, 0.25f, 0), bottom));
        const float y0 = kSlabTop + 0.2f + kTopHalf;
        const BodyId ghost =
            w.createBody(test::boxDef(Vec3::Constant(kTopHalf), 1.0f, Vec3(-0.5f, y0, 0), top));
        const BodyId twin =
            w.createBody(test::boxDef(Vec3::Constant(kTopHalf), 1.0f, Vec3(0.5f, y0, 0), top));
        w.ignoreCollision(slab, ghost);
        EXPECT_TRUE(w.collisionIgnored(ghost, slab));
        EXPECT_FALSE(w.collisionIgnored(twin, slab));
        for (int s = 0; s < 60; ++s) {
          if (switchMidway && s == 6)
            w.requestSwitch(ghost, top == R::Rigid ? R::Particles : R::Rigid);
          w.step();
        }
        const std::string what =
            std::string("bottom ") + (bottom == R::Rigid ? "rigid" : "particles") + ", top " +
            (top == R::Rigid ? "rigid" : "particles") + (switchMidway ? ", switched" : "");
        EXPECT_NEAR(w.bounds(ghost).min.y(), 0.0f, kTell) << what;
        EXPECT_NEAR(w.bounds(twin).min.y(), kSlabTop, kTell) << what;
      }
}

// Ignoring a pair that already touches drops the contact now (Bullet's existing pair is
// rebuilt); restoring it before they meet lets them collide again.
TEST(CollisionFiltering, IgnoreTakesEffectNowAndRestoreUndoesIt) {
  using R = Representation;
  for (R top : {R::Rigid, R::Particles}) {
    HybridWorld w;
    w.addStaticPlane(Vec3::UnitY(), 0.0f);
    const BodyId slab =
        w.createBody(test::boxDef(Vec3(1.0f, 0.25f, 1.0f), 5.0f, Vec3(0, 0.25f, 0)));
    const BodyId resting = w.createBody(
        test::boxDef(Vec3::Constant(kTopHalf), 1.0f, Vec3(-0.5f, kSlabTop + kTopHalf, 0), top));
    const BodyId restored = w.createBody(test::boxDef(
        Vec3::Constant(kTopHalf), 1.0f, Vec3(0.5f, kSlabTop + 0.2f + kTopHalf, 0), top));
    w.ignoreCollision(restored, slab);
    test::simulate(w, 8);  // `resting` rests on the slab; `restored` (0.2 m above it: 12 steps) has
                           // not reached it
    EXPECT_NEAR(w.bounds(resting).min.y(), kSlabTop, kTell);
    w.ignoreCollision(resting, slab);
    w.ignoreCollision(restored, slab, false);
    EXPECT_FALSE(w.collisionIgnored(restored, slab));
    test::simulate(w, 60);
    EXPECT_NEAR(w.bounds(resting).min.y(), 0.0f, kTell);
    EXPECT_NEAR(w.bounds(restored).min.y(), kSlabTop, kTell);
  }
}

TEST(CollisionFiltering, IgnoreListRefusesBadIdsAndForgetsDestroyedBodies) {
  HybridWorld w;
  const BodyId a = w.createBody(test::boxDef(Vec3::Constant(0.5f), 1, Vec3(0, 1, 0)));
  const BodyId b = w.createBody(test::boxDef(Vec3::Constant(0.5f), 1, Vec3(2, 1, 0)));
  const std::uint64_t before = w.stateHash();
  EXPECT_THROW(w.ignoreCollision(a, a), Error);
  EXPECT_THROW(w.ignoreCollision(a, BodyId{}), Error);
  EXPECT_FALSE(w.collisionIgnored(a, b));
  EXPECT_EQ(w.stateHash(), before);
  w.ignoreCollision(a, b);
  w.destroyBody(b);
  EXPECT_THROW(w.ignoreCollision(a, b), Error);  // stale
  const BodyId c = w.createBody(test::boxDef(Vec3::Constant(0.5f), 1, Vec3(2, 1, 0)));
  EXPECT_EQ(c.index, b.index);  // the slot is reused, its pairs are not
  EXPECT_FALSE(w.collisionIgnored(a, c));
}

TEST(CollisionFiltering, QueryMaskSkipsLayers) {
  HybridWorld w;
  CollisionFilter ground;
  ground.layer = 8u;
  const StaticId g = w.addStaticPlane(Vec3::UnitY(), 0.0f, {}, ground);
  BodyDef d = test::boxDef(Vec3::Constant(0.5f), 1, Vec3(0, 2, 0));
  d.filter.layer = 2u;
  const BodyId b = w.createBody(d);
  const Vec3 o(0, 5, 0), down(0, -10, 0);
  EXPECT_EQ(w.rayCast(o, down)->target.body, b);
  QueryFilter notTwo;
  notTwo.mask = ~2u;
  EXPECT_EQ(w.rayCast(o, down, notTwo)->target.staticGeometry, g);
  QueryFilter onlyTwo;
  onlyTwo.mask = 2u;
  w.requestSwitch(b, Representation::Particles);
  w.step();
  EXPECT_EQ(w.rayCast(o, down, onlyTwo)->target.body, b);
  EXPECT_EQ(w.rayCast(o, down, notTwo)->target.staticGeometry, g);
  QueryFilter none;
  none.mask = 1u;  // neither layer 8 nor layer 2
  EXPECT_FALSE(w.rayCast(o, down, none));
  EXPECT_TRUE(w.overlapAabb({Vec3(-1, -1, -1), Vec3(1, 3, 1)}, none).empty());
}

}  // namespace
}  // namespace chimera
