"""Run by install_check.cmake: the chimera package imported from an install prefix (argv[1])
works, carries its stubs and the bundled scenes, and steps a scene."""
import os
import sys

import chimera

site = os.path.realpath(sys.argv[1])
package = os.path.realpath(os.path.dirname(chimera.__file__))
assert package == os.path.join(site, "chimera"), (package, site)
assert os.path.realpath(chimera._chimera.__file__).startswith(package)
for f in ("__init__.pyi", "py.typed"):
    assert os.path.isfile(os.path.join(package, f)), f
assert {"drop", "wall"} <= set(chimera.bundled_scene_names())
scene = chimera.load_scene("wall")
assert os.path.realpath(scene.source).startswith(package), scene.source
world = chimera.SceneWorld(scene, chimera.Mode.Hybrid)
for _ in range(3):
    world.step()
assert world.world.step_count == 3
print("installed chimera package: ok,", package)
