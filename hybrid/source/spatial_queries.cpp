// Spatial queries: rays, swept shapes and overlaps against both representations
// (hybrid/README.md, "Spatial queries"). Rigid bodies and static geometry go through Bullet's
// own queries (rayTest, convexSweepTest, contactTest); particle bodies through their particle
// spheres, culled per group by the bounds stage 6 keeps (detail::ParticlePart::bounds).
#include "world_impl.h"

#include <BulletCollision/NarrowPhaseCollision/btGjkConvexCast.h>
#include <BulletCollision/NarrowPhaseCollision/btRaycastCallback.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace chimera {

using detail::Body;
using detail::bt;
using detail::fail;
using detail::finite;
using detail::fromBt;

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// A ray has no thickness, and a cluster's particles sit on a cubic lattice of spacing at most
// 2 r (bridge/README.md, sampling): a line along a lattice axis midway between four columns
// passes sqrt(2) r from every centre, through the whole body. Rays therefore test each
// particle as a sphere of 1.5 r, which no straight line through the lattice avoids (the
// widest gap a line can take is the axis one, sqrt(2) r); the hit surface lies at most r / 2
// outside the particle spheres (hybrid/README.md, "Spatial queries").
constexpr float kRayRadiusScale = 1.5f;

// Order of results: fraction, then bodies by index, then static geometry by index.
bool targetLess(const QueryTarget& a, const QueryTarget& b) {
  if (a.body.isSet() != b.body.isSet()) return a.body.isSet();
  return a.body.isSet() ? a.body.index < b.body.index
                        : a.staticGeometry.index < b.staticGeometry.index;
}
bool targetEqual(const QueryTarget& a, const QueryTarget& b) {
  return a.body == b.body && a.staticGeometry == b.staticGeometry;
}
bool hitLess(const QueryHit& a, const QueryHit& b) {
  if (a.fraction != b.fraction) return a.fraction < b.fraction;
  return targetLess(a.target, b.target);
}

void requireTranslation(const char* call, const Vec3& t) {
  detail::requireFinite(call, t);
  if (!(t.squaredNorm() > 0.0f))
    fail(call, " = ", detail::str(t), " must be non-zero (use overlap for a shape at rest)");
}

// The query shapes: Box, Sphere or Capsule, validated.
void requireQueryShape(const bridge::ShapeDesc& s, const char* call) {
  if (s.type != bridge::ShapeType::Box && s.type != bridge::ShapeType::Sphere &&
      s.type != bridge::ShapeType::Capsule)
    fail(call, ": shape.type = ", bridge::toString(s.type), " must be Box, Sphere or Capsule");
  bridge::validate(s);
}

// Entry fraction of the segment o + t d, t in [0, tMax], into the box (kInf when it misses).
float segmentEntersBox(const Vec3& o, const Vec3& d, const Aabb& box, float tMax) {
  float t0 = 0.0f, t1 = tMax;
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0f) {
      if (o[a] < box.min[a] || o[a] > box.max[a]) return kInf;
      continue;
    }
    const float inv = 1.0f / d[a];
    float ta = (box.min[a] - o[a]) * inv, tb = (box.max[a] - o[a]) * inv;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return kInf;
  }
  return t0;
}

// First fraction in (0, 1] at which o + t d meets the sphere (c, r); kInf when it misses or
// starts inside (a shape containing the origin is not hit from inside, as in Bullet).
float segmentHitsSphere(const Vec3& o, const Vec3& d, const Vec3& c, float r) {
  const Vec3 m = o - c;
  const float cc = m.squaredNorm() - r * r;
  if (cc <= 0.0f) return kInf;
  const float b = m.dot(d);
  if (b >= 0.0f) return kInf;  // moving away
  const float a = d.squaredNorm();
  const float disc = b * b - a * cc;
  if (disc < 0.0f) return kInf;
  const float t = (-b - std::sqrt(disc)) / a;
  return t <= 1.0f ? t : kInf;
}

// The point of the segment [p, q] closest to x.
Vec3 closestOnSegment(const Vec3& p, const Vec3& q, const Vec3& x) {
  const Vec3 e = q - p;
  const float l2 = e.squaredNorm();
  const float s = l2 > 0.0f ? std::clamp((x - p).dot(e) / l2, 0.0f, 1.0f) : 0.0f;
  return p + s * e;
}

// True when the sphere (c, r) intersects `shape` placed at `pose`.
bool shapeOverlapsSphere(const bridge::ShapeDesc& shape, const Pose& pose, const Vec3& c, float r) {
  const Vec3 local = pose.orientation.conjugate() * (c - pose.position);
  switch (shape.type) {
    case bridge::ShapeType::Box: {
      const Vec3 q = local.cwiseMax(-shape.halfExtents).cwiseMin(shape.halfExtents);
      return (local - q).squaredNorm() < r * r;
    }
    case bridge::ShapeType::Sphere:
      return local.squaredNorm() < (shape.radius + r) * (shape.radius + r);
    default: {  // Capsule
      Vec3 h = Vec3::Zero();
      h[shape.axis] = shape.halfHeight;
      const float R = shape.radius + r;
      return (local - closestOnSegment(-h, h, local)).squaredNorm() < R * R;
    }
  }
}

// World bounds of `shape` at `pose`.
Aabb shapeBounds(const bridge::ShapeDesc& shape, const Pose& pose) {
  const Aabb local = bridge::localBounds(shape);
  const Vec3 centre = 0.5f * (local.min + local.max), half = 0.5f * (local.max - local.min);
  const Vec3 extent = pose.orientation.toRotationMatrix().cwiseAbs() * half;
  const Vec3 c = pose.position + pose.orientation * centre;
  return {c - extent, c + extent};
}

// The group's bounds as rays see its particles (spheres of kRayRadiusScale r).
Aabb rayBounds(const detail::ParticlePart& p) {
  return detail::inflate(p.bounds, (kRayRadiusScale - 1.0f) * p.maxRadius);
}

btTransform btPose(const Pose& p) {
  return btTransform(bt(p.orientation), bt(p.position));
}

}  // namespace

// One query's shared state: the filter and the mapping from Bullet objects to targets.
struct QueryContext {
  const chimera::detail::SlotPool<BodyTag>& bodySlots;
  const chimera::detail::SlotPool<StaticTag>& staticSlots;
  const std::vector<Body>& bodies;
  const std::vector<detail::StaticGeometry>& statics;
  const QueryFilter& filter;

  bool accept(const QueryTarget& t) const {
    if (t.body.isSet() ? !filter.bodies : !filter.statics) return false;
    const std::uint32_t layer = t.body.isSet() ? bodies[t.body.index].def.filter.layer
                                               : statics[t.staticGeometry.index].filter.layer;
    if ((layer & filter.mask) == 0u) return false;
    return !filter.accept || filter.accept(t);
  }
  // The target of a Bullet object: a body (user index = body slot) or static geometry (user
  // index -1, user index 2 = static slot).
  QueryTarget targetOf(const btCollisionObject& o) const {
    QueryTarget t;
    if (o.getUserIndex() >= 0)
      t.body = bodySlots.idOf(std::uint32_t(o.getUserIndex()));
    else
      t.staticGeometry = staticSlots.idOf(std::uint32_t(o.getUserIndex2()));
    return t;
  }
  bool acceptProxy(const btBroadphaseProxy* p) const {
    return accept(targetOf(*static_cast<const btCollisionObject*>(p->m_clientObject)));
  }
  QueryTarget particleTarget(std::uint32_t k) const {
    QueryTarget t;
    t.body = bodySlots.idOf(k);
    t.representation = Representation::Particles;
    return t;
  }
};

namespace {

// Bullet's rayTest, keeping the first hit of each target (all) or only the closest.
struct RayCollector : btCollisionWorld::RayResultCallback {
  RayCollector(const QueryContext& c, bool a, std::vector<QueryHit>& o) : ctx(c), all(a), out(o) {
    m_flags |= btTriangleRaycastCallback::kF_UseGjkConvexCastRaytest;
  }
  const QueryContext& ctx;
  bool all;
  std::vector<QueryHit>& out;
  btVector3 from, to;

  bool needsCollision(btBroadphaseProxy* p) const override {
    return ctx.acceptProxy(p);  // the QueryFilter decides, not Bullet's group and mask
  }
  btScalar addSingleResult(btCollisionWorld::LocalRayResult& r, bool normalInWorld) override {
    QueryHit h;
    h.target = ctx.targetOf(*r.m_collisionObject);
    h.fraction = r.m_hitFraction;
    const btVector3 n =
        normalInWorld ? r.m_hitNormalLocal
                      : r.m_collisionObject->getWorldTransform().getBasis() * r.m_hitNormalLocal;
    h.normal = fromBt(n).normalized();
    h.point = fromBt(from.lerp(to, r.m_hitFraction));
    m_collisionObject = r.m_collisionObject;
    if (!all) {
      m_closestHitFraction = r.m_hitFraction;
      out.assign(1, h);
      return r.m_hitFraction;
    }
    out.push_back(h);
    return m_closestHitFraction;  // 1: keep looking
  }
};

// Bullet's convexSweepTest, keeping the closest hit.
struct SweepCollector : btCollisionWorld::ConvexResultCallback {
  explicit SweepCollector(const QueryContext& c) : ctx(c) {}
  const QueryContext& ctx;
  std::optional<QueryHit> best;

  bool needsCollision(btBroadphaseProxy* p) const override { return ctx.acceptProxy(p); }
  btScalar addSingleResult(btCollisionWorld::LocalConvexResult& r, bool normalInWorld) override {
    if (!(r.m_hitFraction > 0.0f)) return m_closestHitFraction;  // overlapping at the start
    QueryHit h;
    h.target = ctx.targetOf(*r.m_hitCollisionObject);
    h.fraction = r.m_hitFraction;
    const btVector3 n =
        normalInWorld ? r.m_hitNormalLocal
                      : r.m_hitCollisionObject->getWorldTransform().getBasis() * r.m_hitNormalLocal;
    h.normal = fromBt(n).normalized();
    h.point = fromBt(r.m_hitPointLocal);  // world space despite the name (Bullet's convention)
    m_closestHitFraction = r.m_hitFraction;
    best = h;
    return r.m_hitFraction;
  }
};

// Bullet's contactTest: every object with a penetrating point.
struct OverlapCollector : btCollisionWorld::ContactResultCallback {
  OverlapCollector(const QueryContext& c, const btCollisionObject& q, std::vector<QueryTarget>& o)
      : ctx(c), query(q), out(o) {}
  const QueryContext& ctx;
  const btCollisionObject& query;
  std::vector<QueryTarget>& out;

  bool needsCollision(btBroadphaseProxy* p) const override { return ctx.acceptProxy(p); }
  btScalar addSingleResult(btManifoldPoint& cp, const btCollisionObjectWrapper* a, int, int,
                           const btCollisionObjectWrapper* b, int, int) override {
    if (!(cp.getDistance() < 0.0f)) return 0.0f;
    const btCollisionObject* other =
        a->getCollisionObject() == &query ? b->getCollisionObject() : a->getCollisionObject();
    const QueryTarget t = ctx.targetOf(*other);
    if (std::none_of(out.begin(), out.end(),
                     [&](const QueryTarget& u) { return targetEqual(t, u); }))
      out.push_back(t);
    return 0.0f;
  }
};

}  // namespace

std::optional<QueryHit> HybridWorld::rayCast(const Vec3& origin, const Vec3& translation,
                                             const QueryFilter& filter) const {
  std::vector<QueryHit> hits;
  detail::requireFinite("rayCast: origin", origin);
  requireTranslation("rayCast: translation", translation);
  const Impl& w = *impl_;
  const QueryContext ctx{w.bodySlots, w.staticSlots, w.bodies, w.statics, filter};
  RayCollector rays(ctx, false, hits);
  rays.from = bt(origin);
  rays.to = bt(origin + translation);
  w.world->rayTest(rays.from, rays.to, rays);
  std::optional<QueryHit> best;
  if (!hits.empty()) best = hits.front();
  float limit = best ? best->fraction : 1.0f;
  // Particle bodies: groups whose bounds the segment enters before the best hit so far.
  for (std::uint32_t k : w.particleBodies) {
    const Body& b = w.bodies[k];
    if (segmentEntersBox(origin, translation, rayBounds(b.particle), limit) == kInf) continue;
    const QueryTarget t = ctx.particleTarget(k);
    if (!ctx.accept(t)) continue;
    const auto x = w.particles.positions(b.particle.group);
    const auto r = w.particles.radii(b.particle.group);
    for (std::size_t i = 0; i < x.size(); ++i) {
      const float f = segmentHitsSphere(origin, translation, x[i], kRayRadiusScale * r[i]);
      if (!(best ? f < limit || (f == limit && targetLess(t, best->target)) : f <= limit)) continue;
      QueryHit h;
      h.target = t;
      h.fraction = f;
      h.point = origin + f * translation;
      h.normal = (h.point - x[i]).normalized();
      best = h;
      limit = f;
    }
  }
  return best;
}

std::vector<QueryHit> HybridWorld::rayCastAll(const Vec3& origin, const Vec3& translation,
                                              const QueryFilter& filter) const {
  std::vector<QueryHit> hits;
  detail::requireFinite("rayCastAll: origin", origin);
  requireTranslation("rayCastAll: translation", translation);
  const Impl& w = *impl_;
  const QueryContext ctx{w.bodySlots, w.staticSlots, w.bodies, w.statics, filter};
  RayCollector rays(ctx, true, hits);
  rays.from = bt(origin);
  rays.to = bt(origin + translation);
  w.world->rayTest(rays.from, rays.to, rays);
  for (std::uint32_t k : w.particleBodies) {
    const Body& b = w.bodies[k];
    if (segmentEntersBox(origin, translation, rayBounds(b.particle), 1.0f) == kInf) continue;
    const QueryTarget t = ctx.particleTarget(k);
    if (!ctx.accept(t)) continue;
    const auto x = w.particles.positions(b.particle.group);
    const auto r = w.particles.radii(b.particle.group);
    QueryHit h;
    h.target = t;
    h.fraction = kInf;
    for (std::size_t i = 0; i < x.size(); ++i) {
      const float f = segmentHitsSphere(origin, translation, x[i], kRayRadiusScale * r[i]);
      if (!(f < h.fraction)) continue;
      h.fraction = f;
      h.point = origin + f * translation;
      h.normal = (h.point - x[i]).normalized();
    }
    if (h.fraction != kInf) hits.push_back(h);
  }
  // One hit per target (a mesh or compound reports one per part hit): its first.
  std::sort(hits.begin(), hits.end(), hitLess);
  std::vector<QueryHit> unique;
  for (const QueryHit& h : hits)
    if (std::none_of(unique.begin(), unique.end(),
                     [&](const QueryHit& u) { return targetEqual(u.target, h.target); }))
      unique.push_back(h);
  return unique;
}

std::optional<QueryHit> HybridWorld::sphereCast(const Vec3& centre, float radius,
                                                const Vec3& translation,
                                                const QueryFilter& filter) const {
  detail::requireFinite("sphereCast: centre", centre);
  detail::requirePositive("sphereCast: radius", radius);
  requireTranslation("sphereCast: translation", translation);
  Pose start;
  start.position = centre;
  return shapeCast(bridge::ShapeDesc::sphere(radius), start, translation, filter);
}

std::optional<QueryHit> HybridWorld::shapeCast(const bridge::ShapeDesc& shape, const Pose& start,
                                               const Vec3& translation,
                                               const QueryFilter& filter) const {
  requireQueryShape(shape, "shapeCast");
  detail::validatePose(start, "shapeCast: start");
  requireTranslation("shapeCast: translation", translation);
  const Impl& w = *impl_;
  const QueryContext ctx{w.bodySlots, w.staticSlots, w.bodies, w.statics, filter};
  const bridge::BulletShape cast = bridge::makeBulletShape(shape);
  const auto* convex = static_cast<const btConvexShape*>(cast.get());
  Pose end = start;
  end.position += translation;
  const btTransform from = btPose(start), to = btPose(end);
  SweepCollector sweep(ctx);
  w.world->convexSweepTest(convex, from, to, sweep);
  std::optional<QueryHit> best = sweep.best;
  float limit = best ? best->fraction : 1.0f;

  // Particle bodies: groups whose bounds meet the swept bounds of the shape.
  const Aabb a0 = shapeBounds(shape, start), a1 = shapeBounds(shape, end);
  const Aabb swept{a0.min.cwiseMin(a1.min), a0.max.cwiseMax(a1.max)};
  const bool sphere = shape.type == bridge::ShapeType::Sphere;
  for (std::uint32_t k : w.particleBodies) {
    const Body& b = w.bodies[k];
    if (!detail::overlap(swept, b.particle.bounds)) continue;
    const QueryTarget t = ctx.particleTarget(k);
    if (!ctx.accept(t)) continue;
    const auto x = w.particles.positions(b.particle.group);
    const auto r = w.particles.radii(b.particle.group);
    for (std::size_t i = 0; i < x.size(); ++i) {
      const Aabb pb{x[i] - Vec3::Constant(r[i]), x[i] + Vec3::Constant(r[i])};
      if (!detail::overlap(swept, pb)) continue;
      float f;
      Vec3 normal;
      if (sphere) {  // exact: the centre's segment against the sphere of radius R + r
        f = segmentHitsSphere(start.position, translation, x[i], shape.radius + r[i]);
        if (f == kInf) continue;
        normal = (start.position + f * translation - x[i]).normalized();
      } else {  // Bullet's GJK convex cast, as convexSweepTest does for a convex target
        if (shapeOverlapsSphere(shape, start, x[i], r[i])) continue;  // overlapping at start
        btSphereShape particle(r[i]);
        btVoronoiSimplexSolver simplex;
        btGjkConvexCast caster(convex, &particle, &simplex);
        btConvexCast::CastResult res;
        res.m_fraction = limit;
        const btTransform at(btQuaternion::getIdentity(), bt(x[i]));
        if (!caster.calcTimeOfImpact(from, to, at, at, res)) continue;
        if (res.m_normal.length2() < 1e-4f) continue;
        f = res.m_fraction;
        normal = fromBt(res.m_normal).normalized();
        // Bullet's normal may point either way along the contact line: out of the particle.
        const Vec3 centreAt = start.position + f * translation;
        if (normal.dot(centreAt - x[i]) < 0.0f) normal = -normal;
      }
      if (!(best ? f < limit || (f == limit && targetLess(t, best->target)) : f <= limit)) continue;
      QueryHit h;
      h.target = t;
      h.fraction = f;
      h.normal = normal;
      h.point = x[i] + r[i] * normal;
      best = h;
      limit = f;
    }
  }
  return best;
}

std::vector<QueryTarget> HybridWorld::overlap(const bridge::ShapeDesc& shape, const Pose& pose,
                                              const QueryFilter& filter) const {
  requireQueryShape(shape, "overlap");
  detail::validatePose(pose, "overlap: pose");
  const Impl& w = *impl_;
  const QueryContext ctx{w.bodySlots, w.staticSlots, w.bodies, w.statics, filter};
  std::vector<QueryTarget> out;
  const bridge::BulletShape probeShape = bridge::makeBulletShape(shape);
  btCollisionObject probe;
  probe.setCollisionShape(probeShape.get());
  probe.setWorldTransform(btPose(pose));
  OverlapCollector contacts(ctx, probe, out);
  w.world->contactTest(&probe, contacts);
  const Aabb box = shapeBounds(shape, pose);
  for (std::uint32_t k : w.particleBodies) {
    const Body& b = w.bodies[k];
    if (!detail::overlap(box, b.particle.bounds)) continue;
    const QueryTarget t = ctx.particleTarget(k);
    if (!ctx.accept(t)) continue;
    const auto x = w.particles.positions(b.particle.group);
    const auto r = w.particles.radii(b.particle.group);
    for (std::size_t i = 0; i < x.size(); ++i)
      if (shapeOverlapsSphere(shape, pose, x[i], r[i])) {
        out.push_back(t);
        break;
      }
  }
  std::sort(out.begin(), out.end(), targetLess);
  return out;
}

std::vector<QueryTarget> HybridWorld::overlapAabb(const Aabb& box,
                                                  const QueryFilter& filter) const {
  detail::requireFinite("overlapAabb: box.min", box.min);
  detail::requireFinite("overlapAabb: box.max", box.max);
  if (!((box.max.array() > box.min.array()).all()))
    fail("overlapAabb: box = ", detail::str(box.min), " .. ", detail::str(box.max),
         " must have max > min on every axis");
  Pose pose;
  pose.position = 0.5f * (box.min + box.max);
  return overlap(bridge::ShapeDesc::box(0.5f * (box.max - box.min)), pose, filter);
}

}  // namespace chimera
