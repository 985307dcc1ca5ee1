#pragma once
/// What one frame shows, built once per frame from a SceneWorld and handed to the Renderer:
/// data flows one way (world -> draw list -> pixels), the renderer asks the world nothing. The
/// viewer and the headless frames share the builder. The builder also remembers the recent
/// switches and fractures of its world (observe() after every step) so that frames, which are
/// sparse, can mark the bodies that changed since a few steps.

#include "body_mesh.h"
#include "image.h"
#include "scene_world.h"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

namespace chimera::compare {

/// How bodies in the Particles representation are drawn.
struct RenderOptions {
  /// As their shape's render mesh deformed by skinning to the particles (body shapes without a
  /// mesh, convex hulls, fall back to spheres).
  bool clusterMeshes = true;
  /// As their particles' spheres; with clusterMeshes too, the mesh is drawn translucent over
  /// them. Both false: spheres.
  bool clusterParticles = false;
};

/// A sphere, m.
struct DrawSphere {
  Vec3 centre = Vec3::Zero();
  float radius = 0.0f;
};

/// Marks on a drawn body (bit flags).
enum DrawFlag : std::uint8_t {
  kDrawSwitched = 1,   ///< Changed representation within the builder's markSteps.
  kDrawFractured = 2,  ///< A fracture fragment, or links of its cluster broke, within markSteps.
};

/// One body as drawn.
struct DrawItem {
  BodyId body;
  Representation representation = Representation::Rigid;
  Pose pose;                                        ///< HybridWorld::transform.
  std::array<float, 3> color = {0.7f, 0.7f, 0.7f};  ///< The body's own colour.
  /// Rigid: the shape drawn at `pose` (body frame). Unused in Particles.
  bridge::ShapeDesc shape;
  /// Particles: the skinned render mesh, world space (empty: none, draw the spheres).
  TriangleMesh skin;
  /// Particles: the particle spheres (empty when only the skin is drawn).
  std::vector<DrawSphere> spheres;
  std::uint8_t flags = 0;    ///< DrawFlag bits.
  int stepsSinceEvent = -1;  ///< Steps since the marked event (-1: no mark).
  DrawSphere bounds;         ///< Sphere around the body's bounds (for labels and outlines).
};

/// Everything a frame shows.
struct DrawList {
  scenes::CameraDesc camera;  ///< The scene's camera.
  struct Plane {
    Vec3 normal = Vec3::UnitY();
    float offset = 0.0f;
  };
  struct Box {
    Vec3 halfExtents = Vec3::Ones();
    Pose pose;
  };
  std::vector<Plane> planes;
  std::vector<Box> boxes;
  std::vector<DrawItem> bodies;
  std::vector<DrawSphere> freeParticles;  ///< Particles of no body (ropes).
  std::optional<DrawSphere> region;       ///< The region of interest (hybrid runs).
  bool translucentSkins = false;          ///< Skins over spheres (RenderOptions::clusterParticles).
  std::uint64_t step = 0;                 ///< The world's step count.
};

/// Builds DrawLists of one SceneWorld (one builder per world: it keeps the skin bindings and
/// the recent events of that world).
class DrawListBuilder {
 public:
  RenderOptions options;
  /// Bodies that switched or broke within this many steps before the frame are marked.
  int markSteps = 30;

  /// Records the step's switches and fractures; call after every SceneWorld::step.
  void observe(const scenes::SceneWorld& w, const HybridStepReport& report);
  /// What `w` shows now. Valid until the next build.
  const DrawList& build(const scenes::SceneWorld& w);
  /// The last list built.
  const DrawList& list() const { return list_; }

  const ClusterSkins& skins() const { return skins_; }

 private:
  struct Event {
    BodyId body;
    std::uint64_t step = 0;
    std::uint8_t flags = 0;
  };
  ClusterSkins skins_;
  DrawList list_;
  std::vector<Event> events_;
  std::vector<std::uint32_t> brokenSeen_;  // by BodyId::index: broken links last observed
  std::vector<BodyId> brokenOwner_;        // by BodyId::index: whose count that is
};

/// Projection * view of `camera` for a viewport of the given aspect ratio (width / height).
Eigen::Matrix4f viewProjection(const scenes::CameraDesc& camera, float aspect);

/// Pixel (x right, y down, origin top left) of a world point in a width x height image seen
/// from `camera`; nothing when it is behind the camera.
std::optional<Eigen::Vector2f> projectToPixel(const scenes::CameraDesc& camera, int width,
                                              int height, const Vec3& p);

/// Draws the event marks of `list` onto `image`, a frame of it rendered from `camera` (null:
/// the list's camera): a tag above each marked body, "P" on yellow (switched to particles), "R"
/// on blue (switched to rigid), "X" on red (broke: a fracture fragment, or links of its cluster
/// broke). Tags of one kind closer than three times their size are drawn once (a wall breaking
/// into many pieces gets a few tags, not a pile).
void drawMarks(Image& image, const DrawList& list, const scenes::CameraDesc* camera = nullptr);

/// A legend strip `width` pixels wide explaining the frames: solid = rigid, light stripes =
/// particles, and the tags of drawMarks (events within the last `markSeconds` s).
Image legend(int width, double markSeconds);

}  // namespace chimera::compare
