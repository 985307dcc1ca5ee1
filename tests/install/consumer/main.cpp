// Uses an installed Chimera: one particle falls freely for one second; the distance it fell must
// match g t^2 / 2 = 4.905 m within 1% (this checks the install links and runs, not precision).
#include <chimera/pbd/particle_world.h>

#include <cmath>
#include <cstdio>

int main() {
  namespace pbd = chimera::pbd;
  pbd::ParticleWorld world;
  pbd::GroupDef def;
  def.particles.resize(1);
  def.particles[0].position = pbd::Vec3(0.0f, 1.0f, 0.0f);
  const pbd::GroupHandle g = world.addGroup(def);
  for (int i = 0; i < 60; ++i) world.step(1.0f / 60.0f);

  const float fell = 1.0f - world.positions(g)[0].y();
  const float expected = 0.5f * 9.81f * 1.0f * 1.0f;
  std::printf("the particle fell %.4f m in 1 s, expected %.4f m\n", fell, expected);
  if (!(std::fabs(fell - expected) < 0.01f * expected)) {
    std::printf("FAIL: the particle did not fall as expected\n");
    return 1;
  }
  return 0;
}
