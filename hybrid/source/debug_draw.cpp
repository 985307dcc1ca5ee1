// HybridWorld::debugDraw: shapes, particles, links, proxies, contacts, bounds and regions of
// interest as lines, spheres, triangles and text (hybrid/README.md, "Debug draw").
#include <chimera/hybrid/debug_draw.h>

#include "world_impl.h"

#include <cstdio>

namespace chimera {

using detail::Body;
using detail::fromBt;

namespace {

constexpr DebugColor kRigid{0.3f, 0.6f, 1.0f, 1.0f};
constexpr DebugColor kParticleBody{1.0f, 0.8f, 0.2f, 1.0f};
constexpr DebugColor kStatic{0.6f, 0.6f, 0.6f, 1.0f};
constexpr DebugColor kSensor{0.3f, 1.0f, 0.4f, 1.0f};
constexpr DebugColor kParticle{1.0f, 0.6f, 0.1f, 1.0f};
constexpr DebugColor kLink{0.9f, 0.9f, 0.9f, 1.0f};
constexpr DebugColor kProxy{0.8f, 0.3f, 1.0f, 1.0f};
constexpr DebugColor kContact{1.0f, 1.0f, 0.0f, 1.0f};
constexpr DebugColor kImpulse{1.0f, 0.2f, 0.2f, 1.0f};
constexpr DebugColor kAabb{0.4f, 0.9f, 0.9f, 1.0f};
constexpr DebugColor kRegion{0.2f, 1.0f, 0.2f, 1.0f};
constexpr DebugColor kJoint{1.0f, 0.4f, 0.7f, 1.0f};
// Contacts: the normal is drawn kNormalLength long, the impulse kImpulseScale m per N s (at
// most kImpulseMax), from the contact point; the point is a sphere of kPointRadius.
constexpr float kNormalLength = 0.1f, kImpulseScale = 0.1f, kImpulseMax = 1.0f;
constexpr float kPointRadius = 0.01f;

// Bullet's shape drawing (btCollisionWorld::debugDrawObject) forwarded to a DebugDraw.
struct Adapter final : btIDebugDraw {
  explicit Adapter(DebugDraw& d) : out(d) {}
  DebugDraw& out;
  DebugColor color;
  int mode = DBG_DrawWireframe;
  void drawLine(const btVector3& a, const btVector3& b, const btVector3&) override {
    out.line(fromBt(a), fromBt(b), color);
  }
  void drawSphere(btScalar r, const btTransform& t, const btVector3&) override {
    out.sphere(fromBt(t.getOrigin()), r, color);
  }
  void drawSphere(const btVector3& p, btScalar r, const btVector3&) override {
    out.sphere(fromBt(p), r, color);
  }
  void drawTriangle(const btVector3& a, const btVector3& b, const btVector3& c, const btVector3&,
                    btScalar) override {
    out.triangle(fromBt(a), fromBt(b), fromBt(c), color);
  }
  void drawContactPoint(const btVector3&, const btVector3&, btScalar, int,
                        const btVector3&) override {}
  void reportErrorWarning(const char*) override {}
  void draw3dText(const btVector3& p, const char* s) override { out.text(fromBt(p), s, color); }
  void setDebugMode(int m) override { mode = m; }
  int getDebugMode() const override { return mode; }
};

// The 12 edges of a box given by its 8 corners (bit i of the index: max along axis i).
template <class Corner>
void boxEdges(DebugDraw& d, Corner&& corner, const DebugColor& c) {
  for (int i = 0; i < 8; ++i)
    for (int axis = 0; axis < 3; ++axis)
      if ((i & (1 << axis)) == 0) d.line(corner(i), corner(i | (1 << axis)), c);
}

void drawAabb(DebugDraw& d, const Aabb& box, const DebugColor& c) {
  boxEdges(
      d,
      [&](int i) {
        return Vec3(i & 1 ? box.max.x() : box.min.x(), i & 2 ? box.max.y() : box.min.y(),
                    i & 4 ? box.max.z() : box.min.z());
      },
      c);
}

// A body's shape at a pose: boxes and spheres directly (exact extents, no frame axes), the
// other shapes through Bullet's drawing of its own shape.
void drawShape(DebugDraw& d, Adapter& a, btCollisionWorld& world, const bridge::ShapeDesc& desc,
               const btCollisionShape& shape, const Pose& pose, const DebugColor& c) {
  if (desc.type == bridge::ShapeType::Box) {
    const Vec3 h = desc.halfExtents;
    boxEdges(
        d,
        [&](int i) {
          const Vec3 local(i & 1 ? h.x() : -h.x(), i & 2 ? h.y() : -h.y(), i & 4 ? h.z() : -h.z());
          return Vec3(pose.position + pose.orientation * local);
        },
        c);
    return;
  }
  if (desc.type == bridge::ShapeType::Sphere) {
    d.sphere(pose.position, desc.radius, c);
    return;
  }
  a.color = c;
  world.debugDrawObject(btTransform(detail::bt(pose.orientation), detail::bt(pose.position)),
                        &shape, btVector3(c.r, c.g, c.b));
}

}  // namespace

void HybridWorld::debugDraw(DebugDraw& d, std::uint32_t flags) const {
  const Impl& w = *impl_;
  Adapter adapter(d);
  btDiscreteDynamicsWorld& world = *w.world;
  btIDebugDraw* previous = world.getDebugDrawer();
  world.setDebugDrawer(&adapter);

  if (flags & kDrawShapes) {
    for (std::uint32_t i = 0; i < w.bodies.size(); ++i) {
      const Body& b = w.bodies[i];
      if (!b.alive) continue;
      const bool particles = b.rep == Representation::Particles;
      Pose pose = b.particle.pose;
      if (!particles) {
        const btTransform& t = b.rigid.body->getWorldTransform();
        pose = {fromBt(t.getOrigin()), detail::fromBt(t.getRotation())};
      }
      drawShape(d, adapter, world, b.def.shape, *b.rigid.shape.get(), pose,
                b.def.sensor ? kSensor
                : particles  ? kParticleBody
                             : kRigid);
    }
    for (const detail::StaticGeometry& g : w.statics) {
      if (!g.body) continue;
      adapter.color = g.sensor ? kSensor : kStatic;
      world.debugDrawObject(g.body->getWorldTransform(), g.shape.get(),
                            btVector3(adapter.color.r, adapter.color.g, adapter.color.b));
    }
  }
  if (flags & (kDrawParticles | kDrawLinks)) {
    for (std::uint32_t i : w.particleBodies) {
      const Body& b = w.bodies[i];
      const std::span<const Vec3> x = w.particles.positions(b.particle.group);
      if (flags & kDrawParticles) {
        const std::span<const float> r = w.particles.radii(b.particle.group);
        for (std::size_t k = 0; k < x.size(); ++k) d.sphere(x[k], r[k], kParticle);
      }
      if ((flags & kDrawLinks) && b.cluster &&
          b.cluster->settings.model != bridge::ClusterModel::ShapeMatching) {
        const std::vector<bridge::ClusterLink>& links = b.cluster->links;
        for (std::uint32_t k = 0; k < links.size(); ++k)
          if (!w.particles.isBroken(b.particle.group, k))
            d.line(x[links[k].a], x[links[k].b], kLink);
      }
    }
    for (const detail::Rope& r : w.ropes) {
      if (!r.group.isSet()) continue;
      const std::span<const Vec3> x = w.particles.positions(r.group);
      if (flags & kDrawParticles) {
        const std::span<const float> rad = w.particles.radii(r.group);
        for (std::size_t k = 0; k < x.size(); ++k) d.sphere(x[k], rad[k], kParticle);
      }
      if (flags & kDrawLinks)
        for (std::size_t k = 0; k + 1 < x.size(); ++k) d.line(x[k], x[k + 1], kLink);
    }
  }
  if (flags & kDrawProxies) {
    for (const Body& b : w.bodies) {
      if (!b.alive || !b.proxy.handle.isSet() || b.proxy.parked) continue;
      drawShape(d, adapter, world, b.def.shape, *b.rigid.shape.get(),
                w.particles.rigidProxyPose(b.proxy.handle), kProxy);
    }
  }
  if (flags & kDrawContacts) {
    char label[32];
    for (const ContactEvent& e : w.report.contacts) {
      if (e.phase == ContactPhase::End) continue;
      d.sphere(e.point, kPointRadius, kContact);
      d.line(e.point, e.point + kNormalLength * e.normal, kContact);
      const Vec3 tip = e.point + std::min(kImpulseMax, kImpulseScale * e.normalImpulse) * e.normal;
      d.line(e.point, tip, kImpulse);
      std::snprintf(label, sizeof label, "%.3g N s", double(e.normalImpulse));
      d.text(tip, label, kImpulse);
    }
  }
  if (flags & kDrawJoints) {
    // Each joint: a sphere on both anchors, a line from each body's centre of mass to its
    // anchor and one between the anchors (the joint's stretch), and a hinge's axis as A
    // carries it, 0.2 m long through A's anchor.
    for (std::uint32_t k = 0; k < w.joints.size(); ++k) {
      const detail::Joint& j = w.joints[k];
      if (!j.alive) continue;
      const JointState st = jointState(w.jointSlots.idOf(k));
      d.sphere(st.anchorA, kPointRadius, kJoint);
      d.sphere(st.anchorB, kPointRadius, kJoint);
      d.line(centerOfMass(w.idOf(j.a)), st.anchorA, kJoint);
      if (j.b != detail::kNone) d.line(centerOfMass(w.idOf(j.b)), st.anchorB, kJoint);
      d.line(st.anchorA, st.anchorB, kJoint);
      if (j.def.kind == JointKind::Hinge)
        d.line(st.anchorA - 0.1f * st.axisA, st.anchorA + 0.1f * st.axisA, kJoint);
    }
  }
  if (flags & kDrawAabbs) {
    for (std::uint32_t i = 0; i < w.bodies.size(); ++i)
      if (w.bodies[i].alive) drawAabb(d, bounds(w.idOf(i)), kAabb);
  }
  if (flags & kDrawRegionOfInterest) {
    for (const Aabb& box : w.roiBoxes) drawAabb(d, box, kRegion);
    for (std::size_t k = 0; k < w.roiCentres.size(); ++k)
      d.sphere(w.roiCentres[k], w.roiRadii[k], kRegion);
  }
  world.setDebugDrawer(previous);
}

}  // namespace chimera
