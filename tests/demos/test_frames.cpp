// What the frames show: the draw list carries what the renderer draws (and nothing is asked of
// the world while drawing), particle bodies read differently from rigid ones in the pixels,
// switches and fractures are tagged, and a fractured cluster's skin is cut along its broken
// links so that no triangle stretches between fragments.
#include "comparison.h"
#include "draw_list.h"
#include "offscreen_context.h"
#include "renderer.h"
#include "report_files.h"

#include <gtest/gtest.h>

#include <cmath>

namespace chimera::compare {
namespace {

int luminance(const Rgb& p) {
  return (int(p[0]) * 3 + int(p[1]) * 6 + int(p[2])) / 10;
}

// Pixels where the body is: those that differ from the same frame without bodies.
struct Masked {
  Image frame, background;
  bool body(int x, int y) const {
    const Rgb a = frame.get(x, y), b = background.get(x, y);
    return std::abs(int(a[0]) - int(b[0])) + std::abs(int(a[1]) - int(b[1])) +
               std::abs(int(a[2]) - int(b[2])) >
           30;
  }
};

Masked render(const scenes::SceneWorld& w, OffscreenContext& ctx, Renderer& r) {
  DrawListBuilder b;
  DrawList list = b.build(w);
  // Looking at the box where it starts (2 m up).
  scenes::CameraDesc cam;
  cam.eye = Vec3(0.8f, 2.3f, 2.2f);
  cam.target = Vec3(0.0f, 2.0f, 0.0f);
  Masked m;
  r.draw(list, ctx.pixelWidth(), ctx.pixelHeight(), &cam);
  m.frame = ctx.read();
  list.bodies.clear();
  r.draw(list, ctx.pixelWidth(), ctx.pixelHeight(), &cam);
  m.background = ctx.read();
  return m;
}

// The same box at the same place, rigid in one run and particles in the other (drop at t = 0).
// Particles are drawn lighter with light diagonal stripes of period 6 pixels: pixels 3 apart
// along x differ by the stripe contrast, where a rigid box's flat faces give ~0 (except at face
// edges). Thresholds are a factor 3 below / above what is seen, to leave room for rasterisation.
TEST(Frames, ParticleBodiesAreStripedAndLighterAndRigidOnesSolid) {
  const scenes::Scene scene = scenes::loadBundledScene("drop");
  OffscreenContext ctx(240, 180);
  Renderer renderer;
  double contrast[2], light[2];
  int pixels[2];
  for (int k = 0; k < 2; ++k) {
    const scenes::SceneWorld w(scene, k == 0 ? scenes::Mode::Rigid : scenes::Mode::Particles);
    const Masked m = render(w, ctx, renderer);
    double sum = 0, lum = 0;
    int n = 0;
    for (int y = 0; y < m.frame.height; ++y)
      for (int x = 0; x + 3 < m.frame.width; ++x)
        if (m.body(x, y) && m.body(x + 3, y)) {
          sum += std::abs(luminance(m.frame.get(x, y)) - luminance(m.frame.get(x + 3, y)));
          lum += luminance(m.frame.get(x, y));
          ++n;
        }
    ASSERT_GT(n, 200) << "the box is in the frame, mode " << k;
    contrast[k] = sum / n;
    light[k] = lum / n;
    pixels[k] = n;
  }
  EXPECT_GT(contrast[1], 3.0 * contrast[0]) << contrast[0] << " vs " << contrast[1];
  EXPECT_GT(contrast[1], 10.0);
  EXPECT_GT(light[1], light[0] + 10.0);
  // Same box, same place: about the same area (the skin is the box's mesh).
  EXPECT_NEAR(double(pixels[1]), double(pixels[0]), 0.25 * pixels[0]);
}

std::size_t countColour(const Image& im, int x0, int x1, Rgb c) {
  std::size_t n = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = x0; x < x1; ++x) n += im.get(x, y) == c;
  return n;
}

// The wall: the ball hits at ~0.18 s; by 0.5 s the hybrid run has switched bricks to particles
// and fractured some, the particles run has broken links. The frame at 0.5 s tags them (the tags
// are drawn after rendering, so their colours are exact), the frame at 0 tags nothing, and
// both have the legend strip.
TEST(Frames, SwitchesAndFracturesAreTaggedInTheFrameAfterThem) {
  CompareOptions o;
  o.seconds = 0.5;
  o.frameCount = 2;
  o.tileWidth = 320;
  o.tileHeight = 240;
  const Comparison c = runComparison(scenes::loadBundledScene("wall"), o);
  ASSERT_TRUE(c.renderNote.empty()) << c.renderNote;
  EXPECT_EQ(c.markSteps, c.steps);
  const Rgb yellow = {250, 205, 40}, red = {215, 40, 40};
  const auto &rigid = c.runs[0].frames, &particles = c.runs[1].frames, &hybrid = c.runs[2].frames;
  ASSERT_EQ(hybrid.size(), 2u);
  for (const auto* frames : {&rigid, &particles, &hybrid})
    EXPECT_EQ(countColour((*frames)[0], 0, 320, yellow) + countColour((*frames)[0], 0, 320, red),
              0u);
  EXPECT_GT(c.runs[2].toParticles, 0);
  EXPECT_GT(countColour(hybrid[1], 0, 320, yellow), 20u) << "switched to particles";
  EXPECT_GT(countColour(particles[1], 0, 320, red), 20u) << "links broke";
  EXPECT_EQ(countColour(rigid[1], 0, 320, yellow) + countColour(rigid[1], 0, 320, red), 0u);

  const auto dir = std::filesystem::temp_directory_path() / "chimera_demos_tests" / "frames";
  std::filesystem::remove_all(dir);
  writeReport(c, dir);
  const Image frame = readPng(dir / "frame_1.png");
  const Image key = legend(frame.width, 0.5);
  ASSERT_EQ(frame.height, 240 + key.height);
  std::size_t same = 0;
  for (int y = 0; y < key.height; ++y)
    for (int x = 0; x < key.width; ++x) same += frame.get(x, 240 + y) == key.get(x, y);
  EXPECT_EQ(same, std::size_t(key.width) * key.height) << "the legend below the tiles";
  EXPECT_GT(countColour(key, 0, key.width, yellow), 20u);
}

// The all-particles wall after the impact: bricks with broken links are skinned per fragment.
// Every triangle of every skin keeps its edges within 1.5x their rest length (the fragments move
// nearly rigidly; a triangle spanning two fragments would stretch across the gap between them).
TEST(Frames, FracturedClustersAreSkinnedPerFragment) {
  scenes::SceneWorld w(scenes::loadBundledScene("wall"), scenes::Mode::Particles);
  ClusterSkins skins;
  for (int i = 0; i < 30; ++i) w.step();
  int broken = 0, cut = 0;
  std::size_t kept = 0, hidden = 0;
  float worst = 0.0f;
  for (BodyId id : w.world().bodies()) {
    if (brokenLinkCount(w.world(), id) == 0) continue;
    ++broken;
    const TriangleMesh rest = shapeMesh(w.world().clusterTemplate(id)->shape);
    const TriangleMesh* skin = skins.skin(w.world(), id);
    ASSERT_NE(skin, nullptr);
    cut += skin->triangles.size() < rest.triangles.size() ? 1 : 0;
    float bodyWorst = 0.0f;
    for (const auto& t : skin->triangles)
      for (int e = 0; e < 3; ++e) {
        const std::uint32_t a = t[e], b = t[(e + 1) % 3];
        bodyWorst = std::max(bodyWorst, (skin->vertices[a] - skin->vertices[b]).norm() /
                                            (rest.vertices[a] - rest.vertices[b]).norm());
      }
    // The cut along broken links does the work: the stretch rule hides few of what it kept.
    kept += skins.cutTriangles();
    hidden += skins.cutTriangles() - skin->triangles.size();
    // No kept triangle spans two components of the unbroken links.
    const auto t = w.world().clusterTemplate(id);
    std::vector<std::uint32_t> br;
    for (std::uint32_t l = 0; l < t->links.size(); ++l)
      if (w.world().particleWorld().isBroken(w.world().particleGroup(id), l)) br.push_back(l);
    const bridge::SkinBinding b = bridge::bindSkinCut(*t, rest.vertices, br);
    for (const auto& tri : skin->triangles)
      EXPECT_TRUE(b.components[tri[0]] == b.components[tri[1]] &&
                  b.components[tri[0]] == b.components[tri[2]]);
    worst = std::max(worst, bodyWorst);
  }
  EXPECT_GT(broken, 0) << "the ball broke links by 0.5 s";
  EXPECT_GT(cut, 0) << "some skins lost the triangles across their cracks";
  EXPECT_LE(worst, ClusterSkins::kMaxStretch);
  EXPECT_LT(double(hidden), 0.1 * double(kept)) << hidden << " of " << kept;
  std::printf(
      "bricks with broken links: %d (skins cut: %d), triangles kept by the cut %zu, hidden as "
      "stretched %zu, worst drawn edge / rest: %.3f\n",
      broken, cut, kept, hidden, worst);
}

}  // namespace
}  // namespace chimera::compare
