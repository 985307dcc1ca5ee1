// Prints HybridWorld::stateHash() after each step of a bundled scene in one mode, one
// 16-digit hex hash a line, so two builds (or two processes) can be compared with diff.
//   hash_scene SCENE MODE STEPS      SCENE: a bundled name or a .json file;
//                                    MODE: rigid, particles or hybrid
// Exit status: 0, or 2 on bad arguments or a scene that does not load.
#include "scene.h"
#include "scene_world.h"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

namespace {

int usage() {
  std::fprintf(stderr, "usage: hash_scene SCENE rigid|particles|hybrid STEPS\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace chimera::scenes;
  if (argc != 4) return usage();
  const std::string modeName = argv[2];
  Mode mode = Mode::Rigid;
  bool known = false;
  for (Mode m : kAllModes)
    if (modeName == toString(m)) {
      mode = m;
      known = true;
    }
  if (!known) return usage();
  char* end = nullptr;
  const unsigned long long steps = std::strtoull(argv[3], &end, 10);
  if (end == argv[3] || *end != '\0' || steps == 0 || steps > 1000000) return usage();
  try {
    SceneWorld sw(loadBundledScene(argv[1]), mode);
    std::printf("%016llx\n", static_cast<unsigned long long>(sw.world().stateHash()));
    for (unsigned long long i = 0; i < steps; ++i) {
      sw.step();
      std::printf("%016llx\n", static_cast<unsigned long long>(sw.world().stateHash()));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hash_scene: %s\n", e.what());
    return 2;
  }
  return 0;
}
