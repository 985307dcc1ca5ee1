// The limits of limits.h, checked. Every message is "field: value reason (the limit's name and
// value)", so a caller sees what it passed, what is allowed and which constant says so.
#include <chimera/hybrid/limits.h>

#include <cmath>
#include <sstream>

namespace chimera {
namespace {

using namespace limits;

std::string show(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// Throws unless lo <= v <= hi (NaN fails too).
void inRange(double v, double lo, double hi, const std::string& field, const char* unit,
             const char* limitNames) {
  if (v >= lo && v <= hi) return;
  throw Error(field + ": " + show(v) + " is outside [" + show(lo) + ", " + show(hi) + "]" +
              (*unit ? " " : "") + unit + " (" + limitNames + ")");
}

// Throws unless |v| <= hi (NaN fails too).
void atMost(double v, double hi, const std::string& field, const char* unit,
            const char* limitName) {
  if (v <= hi) return;
  throw Error(field + ": " + show(v) + (*unit ? " " : "") + unit + " exceeds " + show(hi) + " (" +
              limitName + ")");
}

void sizeInRange(float v, const std::string& field) {
  inRange(v, kMinSize, kMaxSize, field, "m", "limits::kMinSize, kMaxSize");
}

void pointWithinSize(const Vec3& p, const std::string& field) {
  atMost(p.norm(), kMaxSize, field, "m from the body origin", "limits::kMaxSize");
}

}  // namespace

void validatePositionLimits(const Vec3& x, const std::string& field) {
  for (int i = 0; i < 3; ++i)
    atMost(std::abs(x[i]), kMaxCoordinate, field + "[" + std::to_string(i) + "]", "m",
           "limits::kMaxCoordinate, the world extent");
}

void validateVelocityLimits(const Vec3& linear, const Vec3& angular, const std::string& field) {
  const std::string dot = field.empty() ? "" : field + ".";
  atMost(linear.norm(), kMaxSpeed, dot + "linearVelocity", "m/s", "limits::kMaxSpeed");
  atMost(angular.norm(), kMaxAngularSpeed, dot + "angularVelocity", "rad/s",
         "limits::kMaxAngularSpeed");
}

void validateShapeLimits(const bridge::ShapeDesc& s, const std::string& field) {
  using bridge::ShapeType;
  switch (s.type) {
    case ShapeType::Box:
      for (int i = 0; i < 3; ++i)
        sizeInRange(s.halfExtents[i], field + ".halfExtents[" + std::to_string(i) + "]");
      break;
    case ShapeType::Sphere:
      sizeInRange(s.radius, field + ".radius");
      break;
    case ShapeType::Capsule:
      sizeInRange(s.radius, field + ".radius");
      inRange(s.halfHeight, 0.0, kMaxSize, field + ".halfHeight", "m", "limits::kMaxSize");
      break;
    case ShapeType::Cylinder:
    case ShapeType::Cone:
      sizeInRange(s.radius, field + ".radius");
      sizeInRange(s.halfHeight, field + ".halfHeight");
      break;
    case ShapeType::ConvexHull:
    case ShapeType::TriangleMesh:
      for (std::size_t i = 0; i < s.points.size(); ++i)
        pointWithinSize(s.points[i], field + ".points[" + std::to_string(i) + "]");
      break;
    case ShapeType::Compound:
      for (std::size_t i = 0; i < s.children.size(); ++i) {
        const std::string child = field + ".children[" + std::to_string(i) + "]";
        pointWithinSize(s.children[i].pose.position, child + ".pose.position");
        validateShapeLimits(s.children[i].shape, child + ".shape");
      }
      break;
  }
  atMost(s.margin, kMaxSize, field + ".margin", "m", "limits::kMaxSize");
}

void validateBodyDefLimits(const BodyDef& def) {
  validateShapeLimits(def.shape, "shape");
  inRange(def.mass, kMinMass, kMaxMass, "mass", "kg", "limits::kMinMass, kMaxMass");
  atMost(def.material.friction, kMaxFriction, "material.friction", "", "limits::kMaxFriction");
  validatePositionLimits(def.pose.position, "pose.position");
  validateVelocityLimits(def.linearVelocity, def.angularVelocity, "");
  sizeInRange(def.cluster.particleRadius, "cluster.particleRadius");
  atMost(def.cluster.maxParticles, double(kMaxParticles), "cluster.maxParticles", "",
         "limits::kMaxParticles");
}

void validateSettingsLimits(const HybridSettings& s) {
  atMost(s.gravity.norm(), kMaxGravity, "gravity", "m/s^2", "limits::kMaxGravity");
  inRange(s.fixedDt, kMinDt, kMaxDt, "fixedDt", "s", "limits::kMinDt, kMaxDt");
  inRange(s.substeps, 1, kMaxSubsteps, "substeps", "", "limits::kMaxSubsteps");
  inRange(s.solverIterations, 1, kMaxSolverIterations, "solverIterations", "",
          "limits::kMaxSolverIterations");
  inRange(s.contactSlop, 0.0, kMaxSize, "contactSlop", "m", "limits::kMaxSize");
  inRange(s.ccdMotion, kMinSize, kMaxSize, "ccdMotion", "m", "limits::kMinSize, kMaxSize");
}

void validateRopeDefLimits(const RopeDef& def) {
  atMost(double(def.points.size()), double(kMaxParticles), "points.size()", "particles",
         "limits::kMaxParticles");
  for (std::size_t i = 0; i < def.points.size(); ++i)
    validatePositionLimits(def.points[i], "points[" + std::to_string(i) + "]");
  inRange(def.mass, kMinMass, kMaxMass, "mass", "kg", "limits::kMinMass, kMaxMass");
  sizeInRange(def.radius, "radius");
  atMost(def.material.friction, kMaxFriction, "material.friction", "", "limits::kMaxFriction");
  pointWithinSize(def.startLocal, "startLocal");
  pointWithinSize(def.endLocal, "endLocal");
}

void validateStaticPlaneLimits(const Vec3& normal, float offset) {
  const float n = normal.norm();
  if (!(n >= 1e-6f && std::isfinite(n)))
    throw Error("normal: length " + show(n) +
                " cannot be normalised (needs a finite, non-zero "
                "vector)");
  atMost(std::abs(offset), kMaxCoordinate, "offset", "m",
         "limits::kMaxCoordinate, the world extent");
}

void validateStaticBoxLimits(const Vec3& half, const Pose& pose) {
  for (int i = 0; i < 3; ++i)
    inRange(half[i], kMinSize, kMaxStaticSize, "half[" + std::to_string(i) + "]", "m",
            "limits::kMinSize, kMaxStaticSize");
  validatePositionLimits(pose.position, "pose.position");
}

void validateRunLimits(double seconds, float dt) {
  if (!(seconds > 0.0)) throw Error("seconds: " + show(seconds) + " must be > 0");
  atMost(seconds, kMaxRunSeconds, "seconds", "s", "limits::kMaxRunSeconds");
  inRange(dt, kMinDt, kMaxDt, "dt", "s", "limits::kMinDt, kMaxDt");
  const double steps = std::ceil(seconds / double(dt));
  atMost(steps, double(kMaxStepsPerRun), "seconds / dt", "steps", "limits::kMaxStepsPerRun");
}

void validateCountLimits(std::size_t bodies, std::size_t particles) {
  atMost(double(bodies), double(kMaxBodies), "bodies", "", "limits::kMaxBodies");
  atMost(double(particles), double(kMaxParticles), "particles", "", "limits::kMaxParticles");
}

}  // namespace chimera
