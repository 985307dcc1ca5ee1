// Spatial queries (rayCast, rayCastAll, sphereCast, shapeCast, overlap, overlapAabb): analytic
// hit points and normals against rigid boxes and spheres and static geometry, the same answers
// for a body in either representation, filters, and bad input.
#include "hybrid_fixtures.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace chimera {
namespace {

using test::boxDef;
using test::simulate;

// A world without gravity: bodies stay where they are put, so a query before and after a
// switch sees the same body at the same place.
HybridSettings still() {
  HybridSettings s;
  s.gravity = Vec3::Zero();
  return s;
}

BodyDef sphereDef(float r, const Vec3& at, Representation rep = Representation::Rigid) {
  BodyDef d;
  d.shape = bridge::ShapeDesc::sphere(r);
  d.pose.position = at;
  d.representation = rep;
  return d;
}

float largestRadius(const HybridWorld& w, BodyId id) {
  float r = 0.0f;
  for (float x : w.particleWorld().radii(w.particleGroup(id))) r = std::max(r, x);
  return r;
}

// Bullet's ray test against convex shapes converges its GJK-based cast to ~1e-4 of the ray's
// length scale in single precision; 1e-4 m over rays of ~10 m is what it guarantees.
constexpr float kBulletRay = 1e-4f;

TEST(SpatialQueries, RayHitsRigidBoxFaceAtTheAnalyticPoint) {
  HybridWorld w(still());
  const BodyId box = w.createBody(boxDef(Vec3(0.5f, 0.5f, 0.5f), 1.0f, Vec3(0, 2, 0)));
  const auto hit = w.rayCast(Vec3(-5, 2.2f, 0.1f), Vec3(10, 0, 0));
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->target.body, box);
  EXPECT_FALSE(hit->target.staticGeometry.isSet());
  EXPECT_EQ(hit->target.representation, Representation::Rigid);
  // The face x = -0.5: 4.5 m of 10.
  EXPECT_NEAR(hit->fraction, 0.45f, kBulletRay);
  EXPECT_NEAR(hit->point.x(), -0.5f, 10 * kBulletRay);
  EXPECT_NEAR(hit->point.y(), 2.2f, 1e-6f);  // the ray's own coordinates: float rounding
  EXPECT_NEAR(hit->normal.x(), -1.0f, 1e-5f);
  EXPECT_NEAR(hit->normal.tail<2>().norm(), 0.0f, 1e-3f);
  // Away from the box: nothing.
  EXPECT_FALSE(w.rayCast(Vec3(-5, 3.0f, 0), Vec3(10, 0, 0)));
  // Too short to reach it: nothing.
  EXPECT_FALSE(w.rayCast(Vec3(-5, 2.2f, 0), Vec3(4.4f, 0, 0)));
}

TEST(SpatialQueries, RayHitsRigidSphereAtTheAnalyticPointAndNormal) {
  HybridWorld w(still());
  const Vec3 c(1, 1, 1);
  const float r = 0.5f, b = 0.3f;  // ray passing b from the centre
  const BodyId s = w.createBody(sphereDef(r, c));
  const auto hit = w.rayCast(c + Vec3(-4, b, 0), Vec3(8, 0, 0));
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->target.body, s);
  const Vec3 expected = c + Vec3(-std::sqrt(r * r - b * b), b, 0);  // entry point: x = -0.4
  EXPECT_LT((hit->point - expected).norm(), 10 * kBulletRay);
  EXPECT_LT((hit->normal - (expected - c) / r).norm(), 1e-3f);  // unit normal, GJK accuracy
  EXPECT_NEAR(hit->fraction, (4.0f - 0.4f) / 8.0f, kBulletRay);
}

TEST(SpatialQueries, RayReportsStaticGeometryWithItsId) {
  HybridWorld w(still());
  const StaticId ground = w.addStaticPlane(Vec3::UnitY(), 0.0f);
  Pose p;
  p.position = Vec3(5, 1, 0);
  const StaticId wall = w.addStaticBox(Vec3(0.5f, 1, 2), p);
  const auto down = w.rayCast(Vec3(1, 5, 2), Vec3(0, -10, 0));
  ASSERT_TRUE(down);
  EXPECT_EQ(down->target.staticGeometry, ground);
  EXPECT_FALSE(down->target.body.isSet());
  EXPECT_NEAR(down->fraction, 0.5f, kBulletRay);
  EXPECT_LT((down->normal - Vec3::UnitY()).norm(), 1e-5f);
  const auto side = w.rayCast(Vec3(0, 1, 0.5f), Vec3(10, 0, 0));
  ASSERT_TRUE(side);
  EXPECT_EQ(side->target.staticGeometry, wall);
  EXPECT_NEAR(side->point.x(), 4.5f, 10 * kBulletRay);
  // A removed static is no longer hit.
  w.removeStatic(wall);
  EXPECT_FALSE(w.rayCast(Vec3(0, 1, 0.5f), Vec3(10, 0, 0)));
}

// The same rays hit a body at the same point, within its particle radius, whichever
// representation it is in: the particle spheres lie inside the collision surface, touching it
// from below, and rays see them at 1.5 radii (hybrid/README.md, "Spatial queries"), so a
// particle hit lies between r below and r / 2 above the rigid surface along the ray.
TEST(SpatialQueries, SameRayHitsTheSameBodyPointBeforeAndAfterASwitch) {
  for (const bool isBox : {true, false}) {
    HybridWorld w(still());
    const Vec3 c(0, 1, 0);
    const BodyId id = isBox ? w.createBody(boxDef(Vec3(0.5f, 0.4f, 0.3f), 2.0f, c))
                            : w.createBody(sphereDef(0.45f, c));
    std::vector<std::pair<Vec3, Vec3>> rays;  // origin, translation
    for (int i = 0; i < 24; ++i) {
      const float a = 0.7f + 0.9f * float(i), e = 0.45f * std::sin(1.3f * float(i));
      const Vec3 dir(std::cos(a) * std::cos(e), std::sin(e), std::sin(a) * std::cos(e));
      const Vec3 aim = c + 0.1f * Vec3(std::sin(2.0f * i), std::cos(3.0f * i), std::sin(5.0f * i));
      rays.push_back({aim - 3.0f * dir, 6.0f * dir});
    }
    std::vector<QueryHit> rigid;
    for (const auto& [o, t] : rays) {
      const auto h = w.rayCast(o, t);
      ASSERT_TRUE(h);
      rigid.push_back(*h);
    }
    w.requestSwitch(id, Representation::Particles);
    w.step();
    ASSERT_EQ(w.representation(id), Representation::Particles);
    const float r = largestRadius(w, id);
    float worst = 0.0f;
    for (std::size_t i = 0; i < rays.size(); ++i) {
      const auto h = w.rayCast(rays[i].first, rays[i].second);
      ASSERT_TRUE(h) << "ray " << i;
      EXPECT_EQ(h->target.body, id);
      EXPECT_EQ(h->target.representation, Representation::Particles);
      const float gap = (h->point - rigid[i].point).norm();
      worst = std::max(worst, gap);
      if (isBox) {
        // Flat faces along the lattice: the outermost layer touches the face from inside.
        EXPECT_LE(gap, r) << "ray " << i;
      } else {
        // A curved surface over a cubic lattice steps: the outermost node under a surface point
        // lies between r and (1 + 2 sqrt 3) r deep (a node within the covering radius sqrt(3) r
        // of the point at depth (1 + sqrt 3) r), seen by rays at 1.5 r: at most 3 r along the
        // normal, 3 r / |cos| along the ray.
        const float cosine = std::fabs(rigid[i].normal.dot(rays[i].second.normalized()));
        EXPECT_LE(std::fabs((h->point - rigid[i].point).dot(rigid[i].normal)), 3.0f * r)
            << "ray " << i;
        EXPECT_LE(gap, 3.0f * r / cosine) << "ray " << i;
      }
    }
    std::printf(
        "[ measured ] %s: largest gap between the rigid and the particle hit %.4f m = "
        "%.2f particle radii\n",
        isBox ? "box" : "sphere", worst, worst / r);
    // And back: the rigid answers again.
    w.requestSwitch(id, Representation::Rigid);
    w.step();
    ASSERT_EQ(w.representation(id), Representation::Rigid);
    for (std::size_t i = 0; i < rays.size(); ++i) {
      const auto h = w.rayCast(rays[i].first, rays[i].second);
      ASSERT_TRUE(h);
      EXPECT_EQ(h->target.representation, Representation::Rigid);
      // The fitted pose after two conversions moves the body by far less than a radius.
      EXPECT_LE((h->point - rigid[i].point).norm(), 0.1f * r) << "ray " << i;
    }
  }
}

TEST(SpatialQueries, RayCastAllListsEveryTargetOnceByFraction) {
  HybridWorld w(still());
  const StaticId ground = w.addStaticPlane(Vec3::UnitY(), 0.0f);
  const BodyId a = w.createBody(boxDef(Vec3::Constant(0.5f), 1, Vec3(2, 1, 0)));
  const BodyId b = w.createBody(boxDef(Vec3::Constant(0.5f), 1, Vec3(4, 1, 0)));
  const BodyId c = w.createBody(sphereDef(0.5f, Vec3(6, 1, 0), Representation::Particles));
  w.step();
  // Slanted down along x (y = 1.25 - 0.1 x), through the three bodies, into the ground at
  // x = 12.5.
  const Vec3 o(0, 1.25f, 0.05f), t(15, -1.5f, 0);
  const auto hits = w.rayCastAll(o, t);
  ASSERT_EQ(hits.size(), 4u);
  EXPECT_EQ(hits[0].target.body, a);
  EXPECT_EQ(hits[1].target.body, b);
  EXPECT_EQ(hits[2].target.body, c);
  EXPECT_EQ(hits[2].target.representation, Representation::Particles);
  EXPECT_EQ(hits[3].target.staticGeometry, ground);
  for (std::size_t i = 1; i < hits.size(); ++i) EXPECT_LT(hits[i - 1].fraction, hits[i].fraction);
  // The first hit of each target equals its rayCast with the others filtered out.
  for (const QueryHit& h : hits) {
    QueryFilter only;
    only.accept = [&](const QueryTarget& q) {
      return q.body == h.target.body && q.staticGeometry == h.target.staticGeometry;
    };
    const auto single = w.rayCast(o, t, only);
    ASSERT_TRUE(single);
    EXPECT_EQ(single->fraction, h.fraction);  // same computation, same bits
  }
  // Ground at y = 0: 1.25 - 1.5 f = 0.
  EXPECT_NEAR(hits[3].fraction, 1.25f / 1.5f, kBulletRay);
}

TEST(SpatialQueries, FiltersSkipTargetsAndLookBehindThem) {
  HybridWorld w(still());
  const StaticId ground = w.addStaticPlane(Vec3::UnitY(), 0.0f);
  const BodyId front = w.createBody(boxDef(Vec3::Constant(0.5f), 1, Vec3(0, 1, 0)));
  const BodyId back = w.createBody(boxDef(Vec3::Constant(0.5f), 1, Vec3(0, 1, 3)));
  const Vec3 o(0, 1, -5), t(0, 0, 10);
  EXPECT_EQ(w.rayCast(o, t)->target.body, front);
  QueryFilter skipFront;
  skipFront.accept = [&](const QueryTarget& q) { return !(q.body == front); };
  EXPECT_EQ(w.rayCast(o, t, skipFront)->target.body, back);
  EXPECT_EQ(w.sphereCast(o, 0.2f, t, skipFront)->target.body, back);
  QueryFilter staticsOnly;
  staticsOnly.bodies = false;
  EXPECT_FALSE(w.rayCast(o, t, staticsOnly));
  EXPECT_EQ(w.rayCast(Vec3(0, 5, 0), Vec3(0, -10, 0), staticsOnly)->target.staticGeometry, ground);
  QueryFilter bodiesOnly;
  bodiesOnly.statics = false;
  EXPECT_EQ(w.rayCast(Vec3(0, 5, 0), Vec3(0, -10, 0), bodiesOnly)->target.body, front);
  EXPECT_EQ(w.overlapAabb({Vec3(-1, -1, -1), Vec3(1, 3, 4)}, bodiesOnly).size(), 2u);
  // The same filter works on a particle body.
  w.requestSwitch(front, Representation::Particles);
  w.step();
  EXPECT_EQ(w.rayCast(o, t)->target.body, front);
  EXPECT_EQ(w.rayCast(o, t, skipFront)->target.body, back);
}

// A sphere of radius R swept at a box face stops with its centre R in front of the face.
TEST(SpatialQueries, SphereCastStopsAtTheAnalyticDistance) {
  HybridWorld w(still());
  const BodyId box = w.createBody(boxDef(Vec3::Constant(0.5f), 1, Vec3(0, 1, 0)));
  const float R = 0.25f;
  const auto hit = w.sphereCast(Vec3(-3, 1.1f, 0.2f), R, Vec3(5, 0, 0));
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->target.body, box);
  // Centre at x = -0.75: 2.25 of 5. Bullet's GJK convex cast stops within its tolerance
  // (~1e-3 of the cast's scale in single precision).
  EXPECT_NEAR(hit->fraction, 2.25f / 5.0f, 2e-3f);
  EXPECT_NEAR(hit->point.x(), -0.5f, 1e-2f);
  EXPECT_NEAR(hit->normal.x(), -1.0f, 1e-3f);
  // Against particles: the particle spheres lie within one radius below the surface.
  w.requestSwitch(box, Representation::Particles);
  w.step();
  const float r = largestRadius(w, box);
  const auto p = w.sphereCast(Vec3(-3, 1.1f, 0.2f), R, Vec3(5, 0, 0));
  ASSERT_TRUE(p);
  EXPECT_EQ(p->target.representation, Representation::Particles);
  EXPECT_GE(p->fraction, hit->fraction - 2e-3f);
  EXPECT_LE(p->fraction * 5.0f - 2.25f, r);
  // Exact against one particle sphere: the contact lies on the segment between the centres.
  EXPECT_NEAR((p->point - (Vec3(-3, 1.1f, 0.2f) + p->fraction * Vec3(5, 0, 0))).norm(), R, 1e-4f);
}

TEST(SpatialQueries, BoxAndCapsuleCastsHitFacesAtTheAnalyticDistance) {
  HybridWorld w(still());
  const BodyId target = w.createBody(boxDef(Vec3(0.5f, 1.0f, 1.0f), 1, Vec3(0, 1, 0)));
  Pose start;
  start.position = Vec3(-4, 1, 0);
  // A box of half size 0.2 along x: its front face reaches x = -0.5 when its centre is at
  // -0.7, 3.3 of 6. GJK tolerance as above.
  const auto box =
      w.shapeCast(bridge::ShapeDesc::box(Vec3(0.2f, 0.3f, 0.3f)), start, Vec3(6, 0, 0));
  ASSERT_TRUE(box);
  EXPECT_EQ(box->target.body, target);
  EXPECT_NEAR(box->fraction, 3.3f / 6.0f, 2e-3f);
  EXPECT_NEAR(box->normal.x(), -1.0f, 1e-3f);
  // A capsule lying along x (radius 0.1, half segment 0.3): its tip reaches the face when its
  // centre is at -0.9, 3.1 of 6.
  const auto cap = w.shapeCast(bridge::ShapeDesc::capsule(0.1f, 0.3f, 0), start, Vec3(6, 0, 0));
  ASSERT_TRUE(cap);
  EXPECT_NEAR(cap->fraction, 3.1f / 6.0f, 2e-3f);
  // A shape overlapping the target at its start does not report it.
  Pose inside;
  inside.position = Vec3(0, 1, 0);
  EXPECT_FALSE(w.shapeCast(bridge::ShapeDesc::box(Vec3::Constant(0.1f)), inside, Vec3(0, 0, 0.1f)));
  // Against the particles of the same body: within one particle radius, on the same side.
  w.requestSwitch(target, Representation::Particles);
  w.step();
  const float r = largestRadius(w, target);
  for (const bridge::ShapeDesc& s : {bridge::ShapeDesc::box(Vec3(0.2f, 0.3f, 0.3f)),
                                     bridge::ShapeDesc::capsule(0.1f, 0.3f, 0)}) {
    const auto p = w.shapeCast(s, start, Vec3(6, 0, 0));
    ASSERT_TRUE(p);
    EXPECT_EQ(p->target.body, target);
    const float rigidFraction = s.type == bridge::ShapeType::Box ? box->fraction : cap->fraction;
    EXPECT_GE(p->fraction, rigidFraction - 2e-3f);
    EXPECT_LE((p->fraction - rigidFraction) * 6.0f, r + 1e-2f);  // + GJK tolerance, 6 m cast
    EXPECT_LT(p->normal.x(), -0.5f);                             // facing the caster
  }
}

TEST(SpatialQueries, OverlapFindsTheBodiesInBothRepresentationsAndStatics) {
  HybridWorld w(still());
  const StaticId ground = w.addStaticPlane(Vec3::UnitY(), 0.0f);
  const BodyId rigid = w.createBody(boxDef(Vec3::Constant(0.5f), 1, Vec3(0, 1, 0)));
  const BodyId cluster =
      w.createBody(boxDef(Vec3::Constant(0.5f), 1, Vec3(2, 1, 0), Representation::Particles));
  const BodyId far = w.createBody(sphereDef(0.5f, Vec3(10, 1, 0), Representation::Particles));
  w.step();
  Pose mid;
  mid.position = Vec3(1, 1, 0);
  // A sphere of radius 0.6 at x = 1 reaches both boxes (faces at 0.5 and 1.5), not the far one
  // and not the ground (its bottom is at y = 0.4).
  const auto both = w.overlap(bridge::ShapeDesc::sphere(0.6f), mid);
  ASSERT_EQ(both.size(), 2u);
  EXPECT_EQ(both[0].body, rigid);
  EXPECT_EQ(both[0].representation, Representation::Rigid);
  EXPECT_EQ(both[1].body, cluster);
  EXPECT_EQ(both[1].representation, Representation::Particles);
  // Radius 0.4 reaches neither (a 0.1 m gap to each face; the particles lie inside them).
  EXPECT_TRUE(w.overlap(bridge::ShapeDesc::sphere(0.4f), mid).empty());
  // A box reaching down into the ground and into the cluster only.
  Pose low;
  low.position = Vec3(2, 0.3f, 0);
  const auto boxHits = w.overlap(bridge::ShapeDesc::box(Vec3(0.3f, 0.4f, 0.3f)), low);
  ASSERT_EQ(boxHits.size(), 2u);
  EXPECT_EQ(boxHits[0].body, cluster);
  EXPECT_EQ(boxHits[1].staticGeometry, ground);
  // A capsule along z through the far sphere.
  Pose farPose;
  farPose.position = Vec3(10, 1, -2);
  const auto capHits = w.overlap(bridge::ShapeDesc::capsule(0.2f, 2.5f, 2), farPose);
  ASSERT_EQ(capHits.size(), 1u);
  EXPECT_EQ(capHits[0].body, far);
  // An AABB around all three bodies, above the ground.
  const auto all = w.overlapAabb({Vec3(-1, 0.2f, -1), Vec3(11, 2, 1)});
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[2].body, far);
  // The same answers once the rigid box is particles and the cluster rigid.
  w.requestSwitch(rigid, Representation::Particles);
  w.requestSwitch(cluster, Representation::Rigid);
  w.step();
  const auto swapped = w.overlap(bridge::ShapeDesc::sphere(0.6f), mid);
  ASSERT_EQ(swapped.size(), 2u);
  EXPECT_EQ(swapped[0].representation, Representation::Particles);
  EXPECT_EQ(swapped[1].representation, Representation::Rigid);
}

// A ray starting inside a shape does not hit it from inside (Bullet's rule for convex shapes,
// and the particle side's for a particle sphere); it still hits what lies ahead.
TEST(SpatialQueries, RayFromInsideAShapeSeesOnlyWhatLiesAhead) {
  HybridWorld w(still());
  const BodyId inside = w.createBody(boxDef(Vec3::Constant(0.5f), 1, Vec3(0, 1, 0)));
  const BodyId ahead = w.createBody(boxDef(Vec3::Constant(0.5f), 1, Vec3(3, 1, 0)));
  const auto hit = w.rayCast(Vec3(0, 1, 0), Vec3(10, 0, 0));
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->target.body, ahead);
  EXPECT_NEAR(hit->point.x(), 2.5f, 1e-3f);  // GJK tolerance as above
  (void)inside;
}

TEST(SpatialQueries, BadInputThrowsAndLeavesTheWorldUnchanged) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  w.createBody(boxDef(Vec3::Constant(0.5f), 1, Vec3(0, 1, 0)));
  w.createBody(boxDef(Vec3::Constant(0.5f), 1, Vec3(2, 1, 0), Representation::Particles));
  simulate(w, 3);
  const std::uint64_t before = w.stateHash();
  const float nan = std::nanf("");
  const Vec3 x = Vec3::UnitX();
  EXPECT_THROW(w.rayCast(Vec3(nan, 0, 0), x), Error);
  EXPECT_THROW(w.rayCast(Vec3::Zero(), Vec3::Zero()), Error);
  EXPECT_THROW(w.rayCastAll(Vec3::Zero(), Vec3(0, INFINITY, 0)), Error);
  EXPECT_THROW(w.sphereCast(Vec3::Zero(), -0.1f, x), Error);
  EXPECT_THROW(w.sphereCast(Vec3::Zero(), 0.0f, x), Error);
  EXPECT_THROW(w.sphereCast(Vec3::Zero(), nan, x), Error);
  EXPECT_THROW(w.sphereCast(Vec3::Zero(), 0.1f, Vec3::Zero()), Error);
  Pose p;
  EXPECT_THROW(w.shapeCast(bridge::ShapeDesc::cylinder(0.1f, 0.2f), p, x), Error);
  EXPECT_THROW(w.shapeCast(bridge::ShapeDesc::box(Vec3(0.1f, -0.1f, 0.1f)), p, x), Error);
  Pose skew;
  skew.orientation = Quat(2, 0, 0, 0);
  EXPECT_THROW(w.shapeCast(bridge::ShapeDesc::sphere(0.1f), skew, x), Error);
  EXPECT_THROW(w.overlap(bridge::ShapeDesc::sphere(-1.0f), p), Error);
  EXPECT_THROW(w.overlap(bridge::ShapeDesc::capsule(0.1f, 0.1f, 5), p), Error);
  EXPECT_THROW(w.overlapAabb({Vec3(1, 1, 1), Vec3(0, 2, 2)}), Error);
  EXPECT_THROW(w.overlapAabb({Vec3(0, 0, 0), Vec3(nan, 1, 1)}), Error);
  try {
    w.sphereCast(Vec3::Zero(), -0.25f, x);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("radius"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("-0.25"), std::string::npos) << e.what();
  }
  EXPECT_EQ(w.stateHash(), before);
  // And the world steps on as if nothing happened: same as a twin that was never queried.
  HybridWorld twin;
  twin.addStaticPlane(Vec3::UnitY(), 0.0f);
  twin.createBody(boxDef(Vec3::Constant(0.5f), 1, Vec3(0, 1, 0)));
  twin.createBody(boxDef(Vec3::Constant(0.5f), 1, Vec3(2, 1, 0), Representation::Particles));
  simulate(twin, 3);
  w.rayCastAll(Vec3(-3, 1, 0), Vec3(8, 0, 0));
  simulate(w, 5);
  simulate(twin, 5);
  EXPECT_EQ(w.stateHash(), twin.stateHash());
}

}  // namespace
}  // namespace chimera
