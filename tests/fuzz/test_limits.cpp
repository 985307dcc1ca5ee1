// The limits of chimera/hybrid/limits.h through their validation functions: every limit
// violated once (just beyond it: the check is exact, so no tolerance), the value at the limit
// accepted, and every message naming the field, the value and the limit.
#include <chimera/hybrid/limits.h>

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>

namespace chimera {
namespace {

using namespace limits;

// Just beyond a limit, in float: the next representable value outward.
float above(float v) {
  return std::nextafter(v, std::numeric_limits<float>::infinity());
}
float below(float v) {
  return std::nextafter(v, -std::numeric_limits<float>::infinity());
}

void expectRefused(const std::function<void()>& call, const std::string& field,
                   const std::string& limit) {
  try {
    call();
    ADD_FAILURE() << "accepted (" << field << ")";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(field + ": "), std::string::npos) << m;
    EXPECT_NE(m.find(limit), std::string::npos) << m;
  }
}

BodyDef goodBody() {
  BodyDef d;
  d.shape = bridge::ShapeDesc::box(Vec3::Constant(0.2f));
  return d;
}

TEST(Limits, ValuesAtTheLimitsAreAccepted) {
  BodyDef d = goodBody();
  d.mass = kMaxMass;
  d.pose.position = Vec3(kMaxCoordinate, -kMaxCoordinate, 0);
  d.linearVelocity = Vec3(kMaxSpeed, 0, 0);
  d.angularVelocity = Vec3(0, 0, kMaxAngularSpeed);
  d.shape = bridge::ShapeDesc::box(Vec3(kMaxSize, kMinSize, 1));
  d.cluster.particleRadius = kMinSize;
  EXPECT_NO_THROW(validateBodyDefLimits(d));
  d.mass = kMinMass;
  EXPECT_NO_THROW(validateBodyDefLimits(d));
  HybridSettings s;
  s.gravity = Vec3(0, -kMaxGravity, 0);
  s.fixedDt = kMinDt;
  s.substeps = kMaxSubsteps;
  s.solverIterations = kMaxSolverIterations;
  EXPECT_NO_THROW(validateSettingsLimits(s));
  s.fixedDt = kMaxDt;
  EXPECT_NO_THROW(validateSettingsLimits(s));
  EXPECT_NO_THROW(validateRunLimits(kMaxRunSeconds, 1.0f / 60.0f));
  EXPECT_NO_THROW(validateCountLimits(kMaxBodies, kMaxParticles));
  EXPECT_NO_THROW(validateStaticBoxLimits(Vec3::Constant(kMaxStaticSize), Pose{}));
  EXPECT_NO_THROW(validateStaticPlaneLimits(Vec3::UnitY(), -kMaxCoordinate));
  RopeDef r;
  r.points = {Vec3::Zero(), Vec3::UnitX()};
  EXPECT_NO_THROW(validateRopeDefLimits(r));
}

TEST(Limits, EveryBodyLimitIsEnforced) {
  struct Case {
    const char* field;
    const char* limit;
    std::function<void(BodyDef&)> change;
  };
  const Case cases[] = {
      {"mass", "kMaxMass", [](BodyDef& d) { d.mass = above(kMaxMass); }},
      {"mass", "kMinMass", [](BodyDef& d) { d.mass = below(kMinMass); }},
      {"pose.position[0]", "kMaxCoordinate", [](BodyDef& d) { d.pose.position.x() = 1e30f; }},
      {"pose.position[2]", "kMaxCoordinate",
       [](BodyDef& d) { d.pose.position.z() = -above(kMaxCoordinate); }},
      {"linearVelocity", "kMaxSpeed", [](BodyDef& d) { d.linearVelocity.y() = above(kMaxSpeed); }},
      {"angularVelocity", "kMaxAngularSpeed",
       [](BodyDef& d) { d.angularVelocity.x() = above(kMaxAngularSpeed); }},
      {"shape.halfExtents[1]", "kMaxSize",
       [](BodyDef& d) { d.shape.halfExtents.y() = above(kMaxSize); }},
      {"shape.halfExtents[0]", "kMinSize",
       [](BodyDef& d) { d.shape.halfExtents.x() = below(kMinSize); }},
      {"shape.radius", "kMinSize",
       [](BodyDef& d) { d.shape = bridge::ShapeDesc::sphere(below(kMinSize)); }},
      {"shape.halfHeight", "kMaxSize",
       [](BodyDef& d) { d.shape = bridge::ShapeDesc::capsule(0.1f, above(kMaxSize)); }},
      {"shape.halfHeight", "kMinSize",
       [](BodyDef& d) { d.shape = bridge::ShapeDesc::cylinder(0.1f, below(kMinSize)); }},
      {"shape.points[1]", "kMaxSize",
       [](BodyDef& d) {
         d.shape = bridge::ShapeDesc::convexHull(
             {Vec3::Zero(), Vec3(2e3f, 0, 0), Vec3::UnitY(), Vec3::UnitZ()});
       }},
      {"shape.children[0].shape.radius", "kMaxSize",
       [](BodyDef& d) {
         d.shape = bridge::ShapeDesc::compound({{Pose{}, bridge::ShapeDesc::sphere(2e3f)}});
       }},
      {"material.friction", "kMaxFriction",
       [](BodyDef& d) { d.material.friction = above(kMaxFriction); }},
      {"cluster.particleRadius", "kMinSize",
       [](BodyDef& d) { d.cluster.particleRadius = below(kMinSize); }},
      {"cluster.maxParticles", "kMaxParticles",
       [](BodyDef& d) { d.cluster.maxParticles = std::uint32_t(kMaxParticles + 1); }},
      {"mass", "kMinMass", [](BodyDef& d) { d.mass = std::numeric_limits<float>::quiet_NaN(); }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.field);
    BodyDef d = goodBody();
    c.change(d);
    expectRefused([&] { validateBodyDefLimits(d); }, c.field, c.limit);
  }
}

TEST(Limits, EverySettingsLimitIsEnforced) {
  struct Case {
    const char* field;
    const char* limit;
    std::function<void(HybridSettings&)> change;
  };
  const Case cases[] = {
      {"gravity", "kMaxGravity", [](HybridSettings& s) { s.gravity = Vec3(0, -1e30f, 0); }},
      {"gravity", "kMaxGravity", [](HybridSettings& s) { s.gravity.x() = above(kMaxGravity); }},
      {"fixedDt", "kMinDt", [](HybridSettings& s) { s.fixedDt = 1e-9f; }},
      {"fixedDt", "kMaxDt", [](HybridSettings& s) { s.fixedDt = above(kMaxDt); }},
      {"substeps", "kMaxSubsteps", [](HybridSettings& s) { s.substeps = kMaxSubsteps + 1; }},
      {"substeps", "kMaxSubsteps", [](HybridSettings& s) { s.substeps = 0; }},
      {"solverIterations", "kMaxSolverIterations",
       [](HybridSettings& s) { s.solverIterations = kMaxSolverIterations + 1; }},
      {"contactSlop", "kMaxSize", [](HybridSettings& s) { s.contactSlop = above(kMaxSize); }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.field);
    HybridSettings s;
    c.change(s);
    expectRefused([&] { validateSettingsLimits(s); }, c.field, c.limit);
  }
}

TEST(Limits, RunsCountsStaticsAndRopesAreBounded) {
  expectRefused([] { validateRunLimits(above(kMaxRunSeconds), 0.05f); }, "seconds",
                "kMaxRunSeconds");
  // 1e-9 s: refused by the dt range before the step count (which would be 4e9).
  expectRefused([] { validateRunLimits(4.0, 1e-9f); }, "dt", "kMinDt");
  // 3600 s at 1e-4 s: 3.6e7 steps.
  expectRefused([] { validateRunLimits(3600.0, kMinDt); }, "seconds / dt", "kMaxStepsPerRun");
  expectRefused([] { validateRunLimits(0.0, 0.01f); }, "seconds", "> 0");
  expectRefused([] { validateCountLimits(kMaxBodies + 1, 0); }, "bodies", "kMaxBodies");
  expectRefused([] { validateCountLimits(1, kMaxParticles + 1); }, "particles", "kMaxParticles");
  expectRefused([] { validateStaticBoxLimits(Vec3(1, above(kMaxStaticSize), 1), Pose{}); },
                "half[1]", "kMaxStaticSize");
  expectRefused([] { validateStaticBoxLimits(Vec3(1, 1, below(kMinSize)), Pose{}); }, "half[2]",
                "kMinSize");
  expectRefused(
      [] {
        validateStaticBoxLimits(Vec3::Ones(), Pose{Vec3(0, 2e4f, 0), Quat::Identity()});
      },
      "pose.position[1]", "kMaxCoordinate");
  expectRefused([] { validateStaticPlaneLimits(Vec3::UnitY(), -above(kMaxCoordinate)); }, "offset",
                "kMaxCoordinate");
  expectRefused([] { validateStaticPlaneLimits(Vec3::Zero(), 0.0f); }, "normal", "non-zero");
  RopeDef r;
  r.points = {Vec3::Zero(), Vec3(1e30f, 0, 0)};
  expectRefused([&] { validateRopeDefLimits(r); }, "points[1][0]", "kMaxCoordinate");
  r.points = {Vec3::Zero(), Vec3::UnitX()};
  r.mass = above(kMaxMass);
  expectRefused([&] { validateRopeDefLimits(r); }, "mass", "kMaxMass");
  r.mass = 0.1f;
  r.radius = below(kMinSize);
  expectRefused([&] { validateRopeDefLimits(r); }, "radius", "kMinSize");
  r.radius = 0.02f;
  r.startLocal = Vec3(0, above(kMaxSize), 0);
  expectRefused([&] { validateRopeDefLimits(r); }, "startLocal", "kMaxSize");
  r.startLocal = Vec3::Zero();
  r.points.assign(kMaxParticles + 1, Vec3::Zero());
  expectRefused([&] { validateRopeDefLimits(r); }, "points.size()", "kMaxParticles");
  expectRefused([] { validatePositionLimits(Vec3(0, 0, 1e30f), "x"); }, "x[2]", "kMaxCoordinate");
  expectRefused([] { validateVelocityLimits(Vec3(0, 0, 1e4f), Vec3::Zero(), "v"); },
                "v.linearVelocity", "kMaxSpeed");
}

// HybridWorld enforces the same limits: createBody, the constructor, ropes and static boxes.
TEST(Limits, HybridWorldRefusesABodyBeyondTheWorldExtent) {
  HybridWorld w;
  BodyDef d = goodBody();
  d.pose.position = Vec3(1e30f, 0, 0);
  expectRefused([&] { (void)w.createBody(d); }, "pose.position[0]", "kMaxCoordinate");
  EXPECT_EQ(w.bodyCount(), 0u);
}

TEST(Limits, HybridWorldRefusesSettingsBeyondTheLimits) {
  HybridSettings s;
  s.fixedDt = 1e-9f;
  expectRefused([&] { HybridWorld w(s); }, "fixedDt", "kMinDt");
  s.fixedDt = 1.0f / 60.0f;
  s.gravity = Vec3(0, -1e30f, 0);
  expectRefused([&] { HybridWorld w(s); }, "gravity", "kMaxGravity");
}

}  // namespace
}  // namespace chimera
