// The showcase scene (issue 9, point 5): a tower of boxes, cylinders and a capsule hit by a
// ball. In the hybrid run the bodies near the impact turn to particles, the breakable boxes
// crack into chunks, and everything comes back to rest as rigid bodies within the 5 s.
#include "scene_world.h"

#include <gtest/gtest.h>

#include <cstdio>

namespace chimera::scenes {
namespace {

// Measured: 5 bodies to particles at the impact (step 11), 3 fractures (slab, base, top box) of
// 2-3 fragments each, the last particle body back to rigid at step 155 of 300; no particle left
// after it (the debris' 1 s lifetime ended at step 121). Bounds: at least 3 impact switches and 2
// fractures (the scene's point: several bodies switch, the boxes crack), and every body rigid,
// with no particle left, by 4 s (a second of margin on the measured 2.6 s: a change of contact
// order may move a rest by some frames, never by a second without a cause worth a look).
TEST(Showcase, BodiesNearTheImpactCrackAndComeBackToRestAsRigidBodies) {
  const Scene scene = loadBundledScene("showcase");
  SceneWorld w(scene, Mode::Hybrid);
  const int steps = int(scene.seconds / double(scene.settings.fixedDt) + 0.5);
  const int by = int(4.0 / double(scene.settings.fixedDt) + 0.5);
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
  EXPECT_LE(lastParticleStep, by) << "a body stayed in particles";
  for (BodyId id : w.world().bodies())
    EXPECT_EQ(w.world().representation(id), Representation::Rigid);
  EXPECT_EQ(w.world().particleWorld().particleCount(), 0u);
}

}  // namespace
}  // namespace chimera::scenes
