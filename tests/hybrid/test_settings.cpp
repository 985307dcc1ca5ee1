// HybridSettings shared with the particle world: gravity and sub-steps come from one place.
#include "hybrid_fixtures.h"

#include <string>

namespace chimera::test {
namespace {

// A cluster in free flight falls by HybridSettings::gravity: the particle world integrates
// gravity exactly, so after t = 30 dt the drop is g t^2 / 2. Tolerance 1e-4 relative: float
// rounding over 120 sub-steps.
TEST(Settings, ParticleWorldUsesTheHybridGravityAndSubsteps) {
  HybridSettings s;
  s.gravity = Vec3(0, -3.0f, 0);
  s.substeps = 4;
  HybridWorld w(s);
  EXPECT_EQ(w.particleWorld().settings().gravity, s.gravity);
  EXPECT_EQ(w.particleWorld().settings().substeps, 4);
  const BodyId c =
      w.createBody(boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(0, 10, 0), Representation::Particles));
  const float y0 = w.centerOfMass(c).y();
  simulate(w, 30);
  const float t = 30.0f * s.fixedDt;
  const float expected = 0.5f * 3.0f * t * t;
  EXPECT_NEAR(y0 - w.centerOfMass(c).y(), expected, 1e-4f * expected);
  // Equal values are accepted.
  s.particles.gravity = s.gravity;
  s.particles.substeps = s.substeps;
  EXPECT_NO_THROW(HybridWorld{s});
}

std::string constructionError(const HybridSettings& s) {
  try {
    HybridWorld w(s);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// A particle gravity or sub-step count that differs from the hybrid one (and from the particle
// world's default) used to be overwritten silently; it is refused, naming the field.
TEST(Settings, ConflictingParticleGravityOrSubstepsIsRefusedNamingTheField) {
  HybridSettings s;
  s.particles.gravity = Vec3(0, -1.62f, 0);
  EXPECT_NE(constructionError(s).find("HybridSettings.particles.gravity"), std::string::npos);
  s = {};
  s.particles.substeps = 3;
  EXPECT_NE(constructionError(s).find("HybridSettings.particles.substeps = 3"), std::string::npos);
}

}  // namespace
}  // namespace chimera::test
