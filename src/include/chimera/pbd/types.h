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
