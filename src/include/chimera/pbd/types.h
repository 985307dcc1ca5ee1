#pragma once
/// Basic math and value types of the particle solver. Single precision throughout, matching
/// Debian's single-precision Bullet.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <limits>

namespace chimera::pbd {

using Vec3 = Eigen::Vector3f;
using Mat3 = Eigen::Matrix3f;
using Quat = Eigen::Quaternionf;

/// Collision filter of a group, a collider or a rigid proxy: 32 layer bits it is in and 32 mask
/// bits of the layers it collides with. Two things collide iff each one's layer meets the
/// other's mask (Bullet's broadphase rule for collision groups and masks).
struct CollisionFilter {
  std::uint32_t layer = 1u;  ///< Layers this belongs to.
  std::uint32_t mask = ~0u;  ///< Layers this collides with.
  /// (layer & o.mask) != 0 && (o.layer & mask) != 0.
  bool collides(const CollisionFilter& o) const {
    return (layer & o.mask) != 0u && (o.layer & mask) != 0u;
  }
  bool operator==(const CollisionFilter&) const = default;
};

/// Axis-aligned bounding box in world space (metres). Empty when min > max.
struct Aabb {
  Vec3 min = Vec3::Constant(std::numeric_limits<float>::infinity());
  Vec3 max = Vec3::Constant(-std::numeric_limits<float>::infinity());
  /// True when the box contains no point.
  bool empty() const { return (min.array() > max.array()).any(); }
};

/// A rigid placement: world position and orientation (unit quaternion).
struct Pose {
  Vec3 position = Vec3::Zero();
  Quat orientation = Quat::Identity();
};

}  // namespace chimera::pbd
