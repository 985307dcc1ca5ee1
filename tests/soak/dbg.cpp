#include "scene.h"
#include "scene_world.h"
#include <cstdio>
using namespace chimera; using namespace chimera::scenes;
int main(int argc, char** argv) {
  SceneWorld sw(loadBundledScene(argv[1]), Mode(std::atoi(argv[2])));
  HybridWorld& w = sw.world();
  int n = std::atoi(argv[3]);
  for (int s = 0; s < n; ++s) {
    const HybridStepReport& rep = sw.step();
    for (auto& e : rep.switches) std::printf("step %d switch body %u\n", s+1, e.body.index);
    for (auto& f : rep.fractures) { std::printf("step %d fracture parent %u ->", s+1, f.parent.index); for (auto id : f.fragments) std::printf(" %u", id.index); std::printf("\n"); }
    for (BodyId id : w.bodies()) { Vec3 c = w.centerOfMass(id); Vec3 v = w.linearVelocity(id); Aabb b = w.bounds(id);
      if (c.y() < 0.06f || argc > 4) std::printf("  step %d body %u rep %d c %.4f %.4f %.4f v %.3f %.3f %.3f minY %.4f m %.3f\n", s+1, id.index, int(w.representation(id)), c.x(), c.y(), c.z(), v.x(), v.y(), v.z(), b.min.y(), w.mass(id)); }
    std::printf("step %d E end %.4f start %.4f ext %.4f cmd %.4f rig %.4f part %.4f wb %.4f rise %s %u %.3f\n", s+1, rep.energy.end, rep.energy.start, rep.energy.external, rep.energy.commands, rep.energy.rigidStep, rep.energy.particleStep, rep.energy.writeBack, rep.energy.largestRiseStage, rep.energy.largestRiseBody.index, rep.energy.largestRise);
  }
}
