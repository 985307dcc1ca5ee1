// DrawListBuilder: one pass over the world per frame; the renderer only reads the list.
#include "draw_list.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace chimera::compare {
namespace {

using Mat4 = Eigen::Matrix4f;

Mat4 lookAt(const Vec3& eye, const Vec3& target, const Vec3& up) {
  const Vec3 f = (target - eye).normalized(), s = f.cross(up).normalized(), u = s.cross(f);
  Mat4 m = Mat4::Identity();
  m.block<1, 3>(0, 0) = s.transpose();
  m.block<1, 3>(1, 0) = u.transpose();
  m.block<1, 3>(2, 0) = -f.transpose();
  m(0, 3) = -s.dot(eye);
  m(1, 3) = -u.dot(eye);
  m(2, 3) = f.dot(eye);
  return m;
}

Mat4 perspective(float fovY, float aspect, float n, float f) {
  const float t = 1.0f / std::tan(0.5f * fovY);
  Mat4 m = Mat4::Zero();
  m(0, 0) = t / aspect;
  m(1, 1) = t;
  m(2, 2) = (f + n) / (n - f);
  m(2, 3) = 2 * f * n / (n - f);
  m(3, 2) = -1;
  return m;
}

void appendSpheres(std::span<const Vec3> x, std::span<const float> r,
                   std::vector<DrawSphere>& out) {
  for (std::size_t i = 0; i < x.size(); ++i) out.push_back({x[i], r[i]});
}

struct Tag {
  char letter;
  Rgb background, ink;
};
constexpr Tag kSwitchedToParticles = {'P', {250, 205, 40}, {20, 20, 20}};
constexpr Tag kSwitchedToRigid = {'R', {50, 120, 230}, {255, 255, 255}};
constexpr Tag kBroke = {'X', {215, 40, 40}, {255, 255, 255}};

// A tag with its top-left corner at (x, y), `scale` font pixels; returns its width.
int drawTag(Image& im, int x, int y, const Tag& t, int scale) {
  const int w = 5 * scale + 4 * scale, h = textHeight(scale) + 4 * scale;
  im.fillRect(x - scale, y - scale, x + w + scale, y + h + scale, {20, 20, 20});
  im.fillRect(x, y, x + w, y + h, t.background);
  im.text(x + 2 * scale, y + 2 * scale, std::string_view(&t.letter, 1), t.ink, scale);
  return w + 2 * scale;
}

// Light diagonal stripes over a swatch, as the shader draws particles.
void stripeRect(Image& im, int x0, int y0, int x1, int y1, Rgb base, int period) {
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      Rgb c = base;
      if (((x + y) / period) % 2 == 1)
        for (auto& ch : c) ch = std::uint8_t((int(ch) * 55 + 255 * 45) / 100);
      im.set(x, y, c);
    }
}

}  // namespace

void drawMarks(Image& image, const DrawList& list, const scenes::CameraDesc* camera) {
  const scenes::CameraDesc& cam = camera ? *camera : list.camera;
  const int scale = image.height >= 300 ? 2 : 1;
  const int size = 9 * scale + 2 * scale;
  std::vector<std::pair<Eigen::Vector2f, char>> drawn;
  for (const DrawItem& item : list.bodies) {
    if (item.flags == 0) continue;
    // Above the body: the top of its bounding sphere.
    const auto p = projectToPixel(cam, image.width, image.height,
                                  item.bounds.centre + Vec3(0, item.bounds.radius, 0));
    if (!p) continue;
    std::vector<const Tag*> tags;
    if (item.flags & kDrawSwitched)
      tags.push_back(item.representation == Representation::Particles ? &kSwitchedToParticles
                                                                      : &kSwitchedToRigid);
    if (item.flags & kDrawFractured) tags.push_back(&kBroke);
    int x = int(std::lround(p->x())) - int(tags.size()) * size / 2,
        y = int(std::lround(p->y())) - size;
    for (const Tag* t : tags) {
      const bool near = std::any_of(drawn.begin(), drawn.end(), [&](const auto& d) {
        return d.second == t->letter &&
               (d.first - Eigen::Vector2f(float(x), float(y))).norm() < 3.0f * float(size);
      });
      if (!near) {
        drawTag(image, x, y, *t, scale);
        drawn.push_back({Eigen::Vector2f(float(x), float(y)), t->letter});
      }
      x += size;
    }
  }
}

Image legend(int width, double markSeconds) {
  const int scale = width >= 900 ? 2 : 1;
  const int h = textHeight(scale) + 10 * scale;
  Image im(std::max(width, 1), h, {250, 250, 250});
  const Rgb ink = {30, 30, 30}, body = {184, 77, 56};
  int x = 4 * scale;
  const int y = 5 * scale, box = textHeight(scale);
  auto label = [&](const char* text) { x += im.text(x, y, text, ink, scale) + 8 * scale; };
  im.fillRect(x, y, x + 2 * box, y + box, body);
  x += 2 * box + 3 * scale;
  label("rigid");
  stripeRect(im, x, y, x + 2 * box, y + box, {220, 166, 155}, 3 * scale);
  x += 2 * box + 3 * scale;
  label("particles");
  x += drawTag(im, x, y - 2 * scale, kSwitchedToParticles, scale) + 2 * scale;
  label("to particles");
  x += drawTag(im, x, y - 2 * scale, kSwitchedToRigid, scale) + 2 * scale;
  label("to rigid");
  x += drawTag(im, x, y - 2 * scale, kBroke, scale) + 2 * scale;
  char last[64];
  std::snprintf(last, sizeof last, "broke   (tags: last %.2g s)", markSeconds);
  label(last);
  return im;
}

Eigen::Matrix4f viewProjection(const scenes::CameraDesc& cam, float aspect) {
  return perspective(cam.fovDegrees * std::numbers::pi_v<float> / 180.0f, aspect, 0.05f, 200.0f) *
         lookAt(cam.eye, cam.target, Vec3::UnitY());
}

std::optional<Eigen::Vector2f> projectToPixel(const scenes::CameraDesc& camera, int width,
                                              int height, const Vec3& p) {
  const Eigen::Vector4f c = viewProjection(camera, float(width) / float(height)) *
                            Eigen::Vector4f(p.x(), p.y(), p.z(), 1);
  if (!(c.w() > 1e-6f)) return std::nullopt;
  return Eigen::Vector2f((0.5f + 0.5f * c.x() / c.w()) * float(width),
                         (0.5f - 0.5f * c.y() / c.w()) * float(height));
}

void DrawListBuilder::observe(const scenes::SceneWorld& sw, const HybridStepReport& report) {
  const HybridWorld& w = sw.world();
  const std::uint64_t step = w.stepCount();
  for (const SwitchEvent& e : report.switches) events_.push_back({e.body, step, kDrawSwitched});
  for (const FractureEvent& f : report.fractures)
    for (BodyId id : f.fragments) events_.push_back({id, step, kDrawFractured});
  // Links that break inside a cluster that stays one body (no fracture policy): the count of
  // broken links of each particle body grows.
  for (BodyId id : w.bodies()) {
    if (w.representation(id) != Representation::Particles) continue;
    const std::uint32_t broken = brokenLinkCount(w, id);
    if (brokenSeen_.size() <= id.index) {
      brokenSeen_.resize(id.index + 1, 0);
      brokenOwner_.resize(id.index + 1);
    }
    if (!(brokenOwner_[id.index] == id)) brokenOwner_[id.index] = id, brokenSeen_[id.index] = 0;
    if (broken > brokenSeen_[id.index]) events_.push_back({id, step, kDrawFractured});
    brokenSeen_[id.index] = broken;
  }
  std::erase_if(events_, [&](const Event& e) { return step - e.step >= std::uint64_t(markSteps); });
}

const DrawList& DrawListBuilder::build(const scenes::SceneWorld& sw) {
  const scenes::Scene& scene = sw.scene();
  const HybridWorld& w = sw.world();
  const pbd::ParticleWorld& pw = w.particleWorld();
  DrawList& d = list_;
  d.camera = scene.camera;
  d.step = w.stepCount();
  d.translucentSkins = options.clusterParticles;
  d.planes.clear();
  d.boxes.clear();
  for (const scenes::StaticDesc& s : scene.statics) {
    if (s.type == scenes::StaticDesc::Type::Plane)
      d.planes.push_back({s.normal, s.offset});
    else
      d.boxes.push_back({s.halfExtents, s.pose});
  }

  const std::vector<BodyId> ids = w.bodies();
  d.bodies.resize(ids.size());
  std::vector<pbd::GroupHandle> bodyGroups;
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const BodyId id = ids[k];
    DrawItem& item = d.bodies[k];
    item.body = id;
    item.representation = w.representation(id);
    item.pose = w.transform(id);
    item.color = sw.color(id);
    item.skin.vertices.clear();
    item.skin.triangles.clear();
    item.spheres.clear();
    const Aabb b = w.bounds(id);
    item.bounds = {0.5f * (b.min + b.max), 0.5f * (b.max - b.min).norm()};
    item.flags = 0;
    item.stepsSinceEvent = -1;
    for (const Event& e : events_)
      if (e.body == id) {
        item.flags |= e.flags;
        const int age = int(d.step - e.step);
        if (item.stepsSinceEvent < 0 || age < item.stepsSinceEvent) item.stepsSinceEvent = age;
      }
    const pbd::GroupHandle g = w.particleGroup(id);
    if (g.isSet()) {
      bodyGroups.push_back(g);
      const TriangleMesh* mesh = options.clusterMeshes ? skins_.skin(w, id) : nullptr;
      if (mesh) item.skin = *mesh;
      if (!mesh || options.clusterParticles)
        appendSpheres(pw.positions(g), pw.radii(g), item.spheres);
    } else {
      item.shape = sw.shape(id);
    }
  }
  skins_.prune();

  d.freeParticles.clear();
  for (pbd::GroupHandle g : pw.groups())
    if (std::find(bodyGroups.begin(), bodyGroups.end(), g) == bodyGroups.end())
      appendSpheres(pw.positions(g), pw.radii(g), d.freeParticles);

  d.region.reset();
  if (scene.region && sw.mode() == scenes::Mode::Hybrid)
    d.region = DrawSphere{sw.regionCentre(), scene.region->radius};
  return d;
}

}  // namespace chimera::compare
