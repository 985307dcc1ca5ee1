#pragma once
// Implementation detail shared by the modules (not API): the input checks behind chimera::Error.
// Every rejection names the field and its value (9 significant digits). Public-but-detail so
// bridge and hybrid use the same helpers through the pbd target's include path (a private
// header would need src/source on their include paths, which the installed package lacks).

#include <chimera/pbd/error.h>
#include <chimera/pbd/types.h>

#include <cmath>
#include <sstream>
#include <string>

namespace chimera::detail {

using pbd::Vec3;

template <class... Parts>
[[noreturn]] void fail(const Parts&... parts) {
  std::ostringstream s;
  s.precision(9);
  (s << ... << parts);
  throw Error(s.str());
}

inline std::string str(const Vec3& v) {
  std::ostringstream s;
  s.precision(9);
  s << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return s.str();
}

inline bool finite(const Vec3& v) {
  return v.allFinite();
}
inline bool finite(float f) {
  return std::isfinite(f);
}

// The field names are built only on failure: string literals go through the const char*
// overloads, so validating in per-step calls allocates nothing.
inline void requireFinite(const char* field, const Vec3& v) {
  if (!finite(v)) fail(field, " must be finite, got ", str(v));
}
inline void requireFinite(const char* field, float f) {
  if (!finite(f)) fail(field, " must be finite, got ", f);
}
inline void requirePositive(const char* field, float f) {
  if (!(std::isfinite(f) && f > 0.0f)) fail(field, " must be finite and > 0, got ", f);
}
inline void requireNonNegative(const char* field, float f) {
  if (!(std::isfinite(f) && f >= 0.0f)) fail(field, " must be finite and >= 0, got ", f);
}

inline void requireFinite(const std::string& field, const Vec3& v) {
  if (!finite(v)) fail(field, " must be finite, got ", str(v));
}
inline void requireFinite(const std::string& field, float f) {
  if (!finite(f)) fail(field, " must be finite, got ", f);
}
inline void requirePositive(const std::string& field, float f) {
  if (!(std::isfinite(f) && f > 0.0f)) fail(field, " must be finite and > 0, got ", f);
}
inline void requireNonNegative(const std::string& field, float f) {
  if (!(std::isfinite(f) && f >= 0.0f)) fail(field, " must be finite and >= 0, got ", f);
}

}  // namespace chimera::detail
