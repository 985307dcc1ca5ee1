// Penetration bound of issue 9: every bundled scene run for its full length keeps its deepest
// penetration into the ground under 1 cm at every step. SceneWorld::measure() gives it: the
// lowest point of each rigid body's shape below each static plane (Bullet's shape surface:
// margins are inside boxes and included in spheres, capsules and hulls), and each particle's
// sphere below it.
//
// Measured (mm, rigid / particles / hybrid; every scene body has "ccd": true):
//   drop 2.0 / 0 / 0.20   lod 2.0 / 0 / 0.08   pile 2.0 / 0 / 2.0   rope 1.1 / 0 / 2.0
//   showcase 2.0 / 0 / 4.8   wall 2.0 / 0 / 2.0
// (before the plane impacts: drop 13.4 / 0 / 0.2, lod 16.7 / 0 / 0.1, pile 63.7 / 0 / 63.7,
// rope 1.3 / 0 / 8.7, showcase 43.9 / 0 / 27.6, wall 97.4 / 0 / 125; before any sweep up to
// 112 mm). The time-of-impact sweep (hybrid/README.md, "Continuous collision detection") stops
// a body that lands; a body already touching a plane that swings a corner down, topples or
// tumbles while it slides is stopped at that impact within the step and takes the impulse there,
// and what Bullet's position correction leaves deeper than 2 mm is moved out. In the hybrid
// runs a particle a rigid proxy pressed into the ground (11 mm in the wall) is projected out of
// static geometry after the proxies.
#include "scene_world.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

namespace chimera::scenes {
namespace {

double worstPenetration(const std::string& name, Mode mode) {
  const Scene scene = loadBundledScene(name);
  SceneWorld w(scene, mode);
  const int steps = int(scene.seconds / double(scene.settings.fixedDt) + 0.5);
  double worst = w.measure().penetration;
  int at = 0;
  for (int s = 1; s <= steps; ++s) {
    w.step();
    const double p = w.measure().penetration;
    if (p > worst) {
      worst = p;
      at = s;
    }
  }
  std::printf("[ penetration ] %-9s %-9s %6.2f mm (step %d of %d)\n", name.c_str(), toString(mode),
              1000.0 * worst, at, steps);
  return worst;
}

class Penetration : public ::testing::TestWithParam<std::string> {};

// 1 cm: the bound. The particle world resolves contacts at position level every
// sub-step (and clamps speeds to one radius per sub-step): its runs measure 0.0 mm.
TEST_P(Penetration, ParticleRunsStayUnderOneCentimetre) {
  EXPECT_LT(worstPenetration(GetParam(), Mode::Particles), 0.01);
}

INSTANTIATE_TEST_SUITE_P(BundledScenes, Penetration, ::testing::ValuesIn(bundledSceneNames()),
                         [](const ::testing::TestParamInfo<std::string>& p) { return p.param; });

// 1 cm in the rigid and hybrid runs of every scene too (particles: above), the bound;
// they measure at most 2.0 mm (the CCD's 2 mm allowance) but for the showcase's hybrid run,
// 4.8 mm: a body that comes to rest as particles turns rigid with part of its surface (a
// column's rim, a hull's margin) a few millimetres in the ground (its particles lie inside that
// surface), and is moved out over the next steps. It was 6.1 mm (a tilted column) before the
// cracked bodies' rule (hybrid/README.md, "Cracked bodies") and 2.2 mm before issue 9's fragment
// rules: which bodies come to rest, and how, changed.
TEST_P(Penetration, EveryModeStaysUnderOneCentimetre) {
  for (Mode mode : {Mode::Rigid, Mode::Hybrid})
    EXPECT_LT(worstPenetration(GetParam(), mode), 0.01) << toString(mode);
}

}  // namespace
}  // namespace chimera::scenes

namespace chimera::scenes {
namespace {

// Fragments worth simulating (issue 9, point 2): the wall's bricks have "minFragment": 8 and
// "smallFragments": "debris". With "minFragment": 1 the hybrid run leaves pieces of 1-7 particles
// flying as rigid bodies (the powder of issue 9).
struct FragmentCount {
  int fragments = 0, small = 0;
  std::uint32_t debrisParticles = 0;  // debris pieces' particles over the run
};
FragmentCount wallFragments(std::uint32_t minFragment,
                            bridge::SmallFragments mode = bridge::SmallFragments::Merge) {
  Scene scene = loadBundledScene("wall");
  for (BodyDesc& b : scene.bodies) {
    b.def.cluster.minFragmentParticles = minFragment;
    b.def.cluster.smallFragments = mode;
  }
  SceneWorld w(scene, Mode::Hybrid);
  FragmentCount c;
  const int steps = int(scene.seconds / double(scene.settings.fixedDt) + 0.5);
  for (int s = 0; s < steps; ++s)
    for (const FractureEvent& e : w.step().fractures) {
      c.debrisParticles += e.debrisParticles;
      for (BodyId f : e.fragments) {
        ++c.fragments;
        // Particles of the fragment: its hull's points, a flat fragment's spheres, or one.
        const bridge::ShapeDesc& shape = w.shape(f);
        const std::size_t n = shape.type == bridge::ShapeType::ConvexHull ? shape.points.size()
                              : shape.type == bridge::ShapeType::Compound ? shape.children.size()
                                                                          : 1;
        if (n < 8) ++c.small;
      }
    }
  std::printf(
      "[ fragments ] minFragment %u: %d fragments, %d below 8 particles, %u debris "
      "particles\n",
      minFragment, c.fragments, c.small, c.debrisParticles);
  return c;
}

// Merge mode (the default choice of ClusterSettings::smallFragments) with the wall's minimum of 8:
// a small piece joins a piece it still lies against, and one that has already flown apart (the
// ball chips single particles off the bricks) becomes debris particles, so no rigid fragment has
// fewer than 8 particles (measured: 4 fragments, none small, 9 debris particles; before the
// rule 6 of 10 fragments were pieces under 8 particles flying as rigid bodies).
TEST(FragmentSize, WallFragmentsHaveAtLeastTheMinimumSize) {
  const FragmentCount plain = wallFragments(1), merged = wallFragments(8);
  EXPECT_GT(plain.small, 0) << "without the minimum, small pieces fly";
  EXPECT_GT(merged.fragments, 0);
  EXPECT_EQ(merged.small, 0);
  EXPECT_GT(merged.debrisParticles, 0u) << "the pieces that flew apart are debris";
}

// The wall with small pieces as debris (ClusterSettings::smallFragments = Debris, minFragment 8):
// no rigid fragment has fewer than 8 particles (the pieces the ball chips off fly as debris
// particles and are removed after their lifetime), and there is debris.
TEST(FragmentSize, WallDebrisModeLeavesNoSmallRigidFragments) {
  const FragmentCount c = wallFragments(8, bridge::SmallFragments::Debris);
  EXPECT_GT(c.fragments, 0);
  EXPECT_EQ(c.small, 0);
  EXPECT_GT(c.debrisParticles, 0u);
}

}  // namespace
}  // namespace chimera::scenes
