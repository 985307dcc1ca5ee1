#pragma once
/// A scene: one description of bodies, shapes, materials, policies, static geometry, ropes, a
/// moving region of interest and a camera, from which every representation is built (all rigid,
/// all particles, hybrid), so the comparison between them is fair.
///
/// Scenes are JSON files under demos/scenes/ (loadScene); the bundled ones are found by name
/// (bundledScenePath). The loader validates everything before it returns, so a scene is either
/// complete and valid or not loaded at all.

#include <chimera/hybrid/hybrid.h>

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace chimera::scenes {

/// One piece of static geometry: the plane n . x = offset (solid below) or a box.
struct StaticDesc {
  enum class Type { Plane, Box } type = Type::Plane;
  Vec3 normal = Vec3::UnitY();      ///< Plane: unit normal.
  float offset = 0.0f;              ///< Plane: n . x of its surface, m.
  Vec3 halfExtents = Vec3::Ones();  ///< Box: half sizes, m.
  Pose pose;                        ///< Box: centre and orientation.
  Material material;
};

/// A body (or a grid of identical bodies) as the scene declares it. `def` holds what the hybrid
/// representation uses: its representation and policies; the all-rigid and all-particles runs
/// override them (see SceneWorld).
struct BodyDesc {
  std::string name;  ///< Unique within the scene; grid copies are name[i].
  BodyDef def;
  std::array<int, 3> gridCount = {1, 1, 1};  ///< Copies along x, y, z (>= 1).
  Vec3 gridSpacing = Vec3::Zero();           ///< m between copies.
  /// Extra x offset of every other row (y index odd), m: brick bonds.
  float rowOffset = 0.0f;
  std::array<float, 3> color = {0.7f, 0.7f, 0.7f};  ///< Linear RGB in [0, 1], for renderers.
};

/// A rope between two points, optionally pinned to named bodies.
struct RopeDesc {
  Vec3 from = Vec3::Zero(), to = Vec3::Zero();  ///< End points, m.
  int segments = 10;                            ///< Links (particles = segments + 1), >= 1.
  float mass = 0.05f;                           ///< kg per particle, > 0.
  float radius = 0.03f;                         ///< m, > 0.
  float compliance = 0.0f;                      ///< m/N, >= 0.
  Material material;
  std::string startBody, endBody;  ///< Names of bodies (empty: free end); must be single bodies.
};

/// A region of interest moving on a straight line from `from` to `to` over the scene duration:
/// a sphere of `radius` (bodies with Policies::regionOfInterest inside it are particles).
struct RegionDesc {
  Vec3 from = Vec3::Zero(), to = Vec3::Zero();
  float radius = 1.0f;  ///< m, > 0.
};

/// Where the renderers look from.
struct CameraDesc {
  Vec3 eye = Vec3(0.0f, 2.0f, 6.0f);
  Vec3 target = Vec3::Zero();
  float fovDegrees = 45.0f;  ///< Vertical field of view, in (1, 170).
};

/// A whole scene.
struct Scene {
  std::string name;
  std::string description;
  std::string source;    ///< File it was loaded from (or the name given to parseScene).
  float seconds = 4.0f;  ///< Default duration of a comparison, s (> 0).
  HybridSettings settings;
  std::vector<StaticDesc> statics;
  std::vector<BodyDesc> bodies;
  std::vector<RopeDesc> ropes;
  std::optional<RegionDesc> region;
  CameraDesc camera;
};

/// Parses a scene from JSON text; `source` names it in error messages. Throws chimera::Error
/// "<source>: <field>: <reason>" on malformed JSON, unknown or missing fields, wrong types and
/// invalid values (including what HybridWorld itself would refuse: every body is built once in a
/// scratch world before the scene is returned).
Scene parseScene(const std::string& text, const std::string& source);

/// Reads and parses a scene file (chimera::Error when it cannot be read or is invalid).
Scene loadScene(const std::filesystem::path& file);

/// Directory holding the bundled scenes (demos/scenes of the source tree, or the directory in
/// the CHIMERA_SCENES_DIR environment variable when set).
std::filesystem::path bundledScenesDirectory();

/// Names of the bundled scenes (file names without .json), sorted.
std::vector<std::string> bundledSceneNames();

/// Loads a bundled scene by name, or a file when `nameOrPath` ends in .json.
Scene loadBundledScene(const std::string& nameOrPath);

}  // namespace chimera::scenes
