#pragma once
/// Debug drawing of a HybridWorld (HybridWorld::debugDraw): the world hands primitives (lines,
/// spheres, triangles, text at points) to a DebugDraw the game implements with its renderer
/// (hybrid/README.md, "Debug draw").

#include <chimera/hybrid/body.h>

#include <cstdint>
#include <string_view>

namespace chimera {

/// Linear RGBA in [0, 1].
struct DebugColor {
  float r = 1.0f, g = 1.0f, b = 1.0f, a = 1.0f;
};

/// What HybridWorld::debugDraw draws: any combination of these bits.
enum DebugDrawFlags : std::uint32_t {
  kDrawShapes = 1u << 0,     ///< Every body's shape at its pose (either representation), statics.
  kDrawParticles = 1u << 1,  ///< Particle spheres of particle bodies and ropes.
  kDrawLinks = 1u << 2,      ///< Unbroken distance links of clusters and ropes.
  kDrawProxies = 1u << 3,    ///< Rigid proxies in use, at their particle-world pose.
  kDrawContacts = 1u << 4,   ///< Last step's contacts: point, normal, impulse (line and text).
  kDrawJoints = 1u << 5,     ///< Joints: anchors, lines to them and between them, hinge axes.
  kDrawAabbs = 1u << 6,      ///< Every body's world bounds.
  kDrawRegionOfInterest = 1u << 7,  ///< The regions of interest (boxes and spheres).
  kDrawAll = 0xffu
};

/// The drawing primitives a game supplies. Every call is one primitive in world space (m).
class DebugDraw {
 public:
  virtual ~DebugDraw() = default;
  virtual void line(const Vec3& from, const Vec3& to, const DebugColor& color) = 0;
  virtual void sphere(const Vec3& centre, float radius, const DebugColor& color) = 0;
  virtual void triangle(const Vec3& a, const Vec3& b, const Vec3& c, const DebugColor& color) = 0;
  /// A label at a world point (valid during the call only).
  virtual void text(const Vec3& at, std::string_view text, const DebugColor& color) = 0;
};

}  // namespace chimera
