#pragma once
/// A scene built into a HybridWorld in one of the three representations, stepped with its
/// moving region of interest, and measured (energy, momentum, penetration, particles).

#include "scene.h"

#include <array>
#include <cstdint>
#include <vector>

namespace chimera::scenes {

/// Which representation a run uses.
enum class Mode : std::uint8_t {
  Rigid,      ///< Every body rigid, no policies (no switches, no fracture).
  Particles,  ///< Every body particles, no policies (breakable links still break); bodies a
              ///< rope is pinned to stay rigid (HybridWorld pins ropes to rigid bodies only).
  Hybrid      ///< As the scene declares: initial representations and policies.
};

/// "rigid", "particles", "hybrid".
const char* toString(Mode m);
/// The three modes in report order.
inline constexpr std::array<Mode, 3> kAllModes = {Mode::Rigid, Mode::Particles, Mode::Hybrid};

/// Totals over the whole world at one instant.
struct Measures {
  double kinetic = 0.0;    ///< J (bodies in their representation's convention, plus ropes).
  double potential = 0.0;  ///< J, -m g . x, zero at the origin.
  Eigen::Vector3d momentum = Eigen::Vector3d::Zero();         ///< kg m/s.
  Eigen::Vector3d angularMomentum = Eigen::Vector3d::Zero();  ///< kg m^2/s about the origin.
  /// Deepest point of any body or particle below a static plane, m (0 when none is below).
  double penetration = 0.0;
  std::uint32_t particles = 0;  ///< Live particles (bodies and ropes).
  int bodies = 0, rigidBodies = 0, particleBodies = 0;
  double energy() const { return kinetic + potential; }
};

/// A scene built in one mode. Holds the world and what the scene knows about each body.
class SceneWorld {
 public:
  /// Builds the world. Throws chimera::Error "bodies[i] (name): reason" (or statics[i],
  /// ropes[i]) when HybridWorld refuses part of the scene.
  SceneWorld(const Scene& scene, Mode mode);

  /// Moves the region of interest to the current time, then steps the world once.
  const HybridStepReport& step();

  HybridWorld& world() { return world_; }
  const HybridWorld& world() const { return world_; }
  const Scene& scene() const { return scene_; }
  Mode mode() const { return mode_; }
  /// Simulated time, s.
  double time() const;
  /// Colour of a live body (fragments take their parent's).
  std::array<float, 3> color(BodyId id) const;
  /// Ropes of the scene, in its order.
  const std::vector<RopeId>& ropes() const { return ropes_; }
  /// Centre of the region of interest now (when the scene has one).
  Vec3 regionCentre() const;

  /// The body's shape in its body frame: the cluster template's, or for a fragment without a
  /// template the one read back from its Bullet shape (cached).
  const bridge::ShapeDesc& shape(BodyId id) const;

  /// Totals now.
  Measures measure() const;

 private:
  void updateRegion();
  Scene scene_;
  Mode mode_;
  HybridWorld world_;
  std::vector<std::array<float, 3>> colors_;  // by BodyId::index
  std::vector<RopeId> ropes_;
  struct CachedShape {
    std::uint32_t generation = ~0u;
    bridge::ShapeDesc shape;
  };
  mutable std::vector<CachedShape> shapes_;  // by BodyId::index, fragments without a template
};

/// Lowest value of n . x over a shape posed at `pose` (collision surface), m.
float lowestAlong(const bridge::ShapeDesc& s, const Pose& pose, const Vec3& n);

}  // namespace chimera::scenes
