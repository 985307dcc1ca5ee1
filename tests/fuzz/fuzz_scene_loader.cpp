// fuzzSceneLoader (fuzz_entries.h): the scene loader must refuse bad files with chimera::Error
// only, and a scene it accepts must run.
#include "fuzz_entries.h"

#include "api_driver.h"
#include "scene_world.h"

#include <cmath>
#include <string>

namespace chimera::fuzz {

void fuzzSceneLoader(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  scenes::Scene scene;
  try {
    scene = scenes::parseScene(text, "fuzz.json");
  } catch (const Error&) {
    return;  // refused with the promised error
  }
  scenes::SceneWorld w(scene, scenes::Mode::Hybrid);
  for (int i = 0; i < 3; ++i) w.step();
  const scenes::Measures m = w.measure();
  if (!std::isfinite(m.energy()) || !m.momentum.allFinite() || !m.angularMomentum.allFinite())
    throw PropertyViolation("an accepted scene has non-finite measures after 3 steps: " + text);
}

}  // namespace chimera::fuzz
