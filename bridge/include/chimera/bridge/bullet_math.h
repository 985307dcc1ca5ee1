#pragma once
/// Bullet <-> Eigen conversions of vectors, quaternions and transforms (float both sides).
/// Includes Bullet's LinearMath: only Bullet-facing code (bridge's bullet_translation.cpp,
/// hybrid) includes this header.

#include <chimera/pbd/types.h>

#include <LinearMath/btQuaternion.h>
#include <LinearMath/btTransform.h>
#include <LinearMath/btVector3.h>

namespace chimera::bridge {

inline btVector3 bt(const pbd::Vec3& v) {
  return btVector3(v.x(), v.y(), v.z());
}
inline pbd::Vec3 fromBt(const btVector3& v) {
  return pbd::Vec3(v.x(), v.y(), v.z());
}
inline btQuaternion bt(const pbd::Quat& q) {
  return btQuaternion(q.x(), q.y(), q.z(), q.w());
}
inline pbd::Quat fromBt(const btQuaternion& q) {
  return pbd::Quat(q.w(), q.x(), q.y(), q.z());
}
inline btTransform bt(const pbd::Pose& p) {
  return btTransform(bt(p.orientation), bt(p.position));
}

}  // namespace chimera::bridge
