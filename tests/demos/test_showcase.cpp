// The showcase scene (issue 9, point 5): a tower of boxes, cylinders and a capsule hit by a
// ball. In the hybrid run the bodies near the impact turn to particles, the breakable boxes
// crack into chunks, and everything comes back to rest as rigid bodies within the 5 s.
#include "scene_world.h"

#include <gtest/gtest.h>

#include <cstdio>

namespace chimera::scenes {
namespace {

// Measured: 5 bodies to particles at the impact (step 11) and 3 more when fragments are hit
// again, 3 fractures (slab, base, top box) into 8 fragments, the last particle body back to
// rigid at step 203 of 300 (155 before a rounding-level change to sphere contacts: the scene is
// chaotic, so which body rests when moves by tens of steps); no particle left after it. Bounds:
// at least 3 impact switches and 2 fractures (the scene's point: several bodies switch, the
// boxes crack), and at the end of the scene's 5 s every body rigid with no particle left (the
// issue's promise).
TEST(Showcase, BodiesNearTheImpactCrackAndComeBackToRestAsRigidBodies) {
  const Scene scene = loadBundledScene("showcase");
  SceneWorld w(scene, Mode::Hybrid);
  const int steps = int(scene.seconds / double(scene.settings.fixedDt) + 0.5);
  int toParticles = 0, toRigid = 0, fractures = 0, fragments = 0, lastParticleStep = 0;
  for (int s = 1; s <= steps; ++s) {
    const HybridStepReport& r = w.step();
    for (const SwitchEvent& e : r.switches) {
      if (e.to == Representation::Particles && e.cause == SwitchCause::Impact) ++toParticles;
      if (e.to == Representation::Rigid && e.cause == SwitchCause::Rest) ++toRigid;
    }
    for (const FractureEvent& e : r.fractures) {
      ++fractures;
      fragments += int(e.fragments.size());
    }
    if (w.world().particleWorld().particleCount() > 0) lastParticleStep = s;
  }
  std::printf(
      "[ showcase ] %d impact switches, %d fractures (%d fragments), %d rest switches, last "
      "particle at step %d of %d\n",
      toParticles, fractures, fragments, toRigid, lastParticleStep, steps);
  EXPECT_GE(toParticles, 3);
  EXPECT_GE(fractures, 2);
  EXPECT_GE(fragments, 2 * fractures) << "a fracture makes at least two bodies";
  EXPECT_GE(toRigid, 1);
  EXPECT_LT(lastParticleStep, steps) << "a body stayed in particles";
  for (BodyId id : w.world().bodies())
    EXPECT_EQ(w.world().representation(id), Representation::Rigid);
  EXPECT_EQ(w.world().particleWorld().particleCount(), 0u);
}

}  // namespace
}  // namespace chimera::scenes
