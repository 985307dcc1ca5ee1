"""Chimera: hybrid rigid-body / particle physics (Bullet + an XPBD particle solver).

Everything is defined by the C++ extension ``chimera._chimera`` (hybrid/python/); this file
adds the two entry points that take a scene by name or path.
"""
import os as _os

from ._chimera import *  # noqa: F401,F403
from ._chimera import Error, Scene, compare_scene as _compare_scene
from . import _chimera

__doc__ = _chimera.__doc__

# Installed packages carry the bundled scenes next to the module; the build tree reads the
# source tree's demos/scenes (compiled in) unless CHIMERA_SCENES_DIR says otherwise.
_PACKAGED_SCENES = _os.path.join(_os.path.dirname(__file__), "scenes")


def _scene_file(name):
    if _os.environ.get("CHIMERA_SCENES_DIR") or not _os.path.isdir(_PACKAGED_SCENES):
        return None
    return _os.path.join(_PACKAGED_SCENES, name + ".json")


def load_scene(name_or_path):
    """A scene: a bundled one by name ("drop", "wall", ...) or a JSON file (a path, or a name
    ending in .json). Raises chimera.Error when it cannot be read or is invalid."""
    if isinstance(name_or_path, Scene):
        return name_or_path
    text = _os.fspath(name_or_path)
    if text.endswith(".json") or _os.sep in text:
        return _chimera.load_scene_file(text)
    packaged = _scene_file(text)
    if packaged is not None and _os.path.isfile(packaged):
        return _chimera.load_scene_file(packaged)
    return _chimera.load_bundled_scene(text)


def bundled_scene_names():
    """Names of the bundled scenes, sorted."""
    if _scene_file("") is not None:
        return sorted(f[:-5] for f in _os.listdir(_PACKAGED_SCENES) if f.endswith(".json"))
    return _chimera.bundled_scene_names()


def compare(scene, seconds=0.0, **options):
    """Runs a scene (a Scene, a bundled name or a path) as all rigid, all particles and hybrid
    for `seconds` (<= 0: the scene's own) and returns a Comparison: ``timeline[mode][column]``
    numpy arrays with timeline.csv's columns, ``summary`` (summary.json as a dict), ``table``,
    ``write_report(dir)``. Options: render (False), frame_count, tile_width, tile_height,
    cluster_spheres. The GIL is released while it runs."""
    return _compare_scene(load_scene(scene), seconds, **options)
