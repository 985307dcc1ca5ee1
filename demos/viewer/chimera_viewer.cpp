// chimera-viewer: the scenes live, all rigid | all particles | hybrid side by side (or one at a
// time), with the same renderer as the headless runner, in a GLFW window with Dear ImGui.
//
//   chimera-viewer [--scene NAME] [--frames N] [--screenshot FILE.png] [--debug-draw]
//
// Controls: space pause, N single step, R restart, F5 save a snapshot of the three runs (held
// in memory, one at a time; HybridWorld::saveSnapshot), F9 load it back (restoreSnapshot);
// right drag orbits the camera, scroll zooms;
// left click on a body switches its representation (the run under the mouse); shift + left
// drag on a body throws it on release (velocity change kThrowGain x the drag in the view
// plane, through HybridWorld::applyImpulse). The panel has the scene, layout, slow motion, how
// live clusters are drawn (skinned meshes and / or particle spheres), live plots of energy,
// momentum and step time, the conversion report of the last switch, and toggles of the debug-draw
// overlay (HybridWorld::debugDraw: shapes, particles, links, proxies, contacts with normals and
// impulses, joints, bounds, regions of interest, drawn over the frame). --frames N quits after N
// frames, stepping once per frame (deterministic), and --screenshot writes the last frame first
// (the Xvfb test uses both); --debug-draw starts with every debug-draw flag on.
#include "image.h"
#include "interaction.h"
#include "renderer.h"

#define GL_GLEXT_PROTOTYPES
#define GLFW_INCLUDE_NONE
#include <GL/gl.h>
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace {

using namespace chimera;
using scenes::Mode;

constexpr int kHistory = 300;  // steps kept for the live plots
constexpr int kPanel = 340;    // pixels on the left for the panel

struct Run {
  std::unique_ptr<scenes::SceneWorld> world;
  compare::DrawListBuilder drawList;
  std::vector<float> energy, momentum, stepMs;
  EnergyLedger ledger;  // the run's totals per stage so far, J
  void record(const HybridStepReport& r) {
    ledger.external += r.energy.external;
    ledger.commands += r.energy.commands;
    ledger.rigidStep += r.energy.rigidStep;
    ledger.particleStep += r.energy.particleStep;
    ledger.writeBack += r.energy.writeBack;
    const scenes::Measures m = world->measure();
    for (auto [v, x] :
         {std::pair{&energy, float(m.energy())}, std::pair{&momentum, float(m.momentum.norm())},
          std::pair{&stepMs, float(r.profile.total)}}) {
      v->push_back(x);
      if (v->size() > kHistory) v->erase(v->begin());
    }
  }
};

struct OrbitCamera {
  Vec3 target = Vec3::Zero();
  float yaw = 0, pitch = 0.3f, distance = 5, fov = 45;
  void from(const scenes::CameraDesc& c) {
    target = c.target;
    const Vec3 d = c.eye - c.target;
    distance = d.norm();
    yaw = std::atan2(d.x(), d.z());
    pitch = std::asin(std::clamp(d.y() / distance, -1.0f, 1.0f));
    fov = c.fovDegrees;
  }
  scenes::CameraDesc desc() const {
    scenes::CameraDesc c;
    c.target = target;
    c.eye = target + distance * Vec3(std::cos(pitch) * std::sin(yaw), std::sin(pitch),
                                     std::cos(pitch) * std::cos(yaw));
    c.fovDegrees = fov;
    return c;
  }
};

// HybridWorld::debugDraw onto ImGui's foreground list: each primitive projected into one
// viewport (the same projection as the switch tags).
struct OverlayDraw final : DebugDraw {
  scenes::CameraDesc camera;
  std::array<int, 4> vp;  // framebuffer viewport (x, y from the bottom, w, h)
  int fh = 1;
  float sx = 1, sy = 1;  // framebuffer -> window pixels
  ImDrawList* out = nullptr;
  Vec3 right = Vec3::UnitX();
  std::optional<ImVec2> at(const Vec3& p) const {
    const auto q = compare::projectToPixel(camera, vp[2], vp[3], p);
    if (!q) return std::nullopt;
    return ImVec2((float(vp[0]) + q->x()) * sx, (float(fh - vp[1] - vp[3]) + q->y()) * sy);
  }
  static ImU32 colour(const DebugColor& c) {
    return IM_COL32(int(255 * c.r), int(255 * c.g), int(255 * c.b), int(255 * c.a));
  }
  void line(const Vec3& a, const Vec3& b, const DebugColor& c) override {
    const auto p = at(a), q = at(b);
    if (p && q) out->AddLine(*p, *q, colour(c));
  }
  void sphere(const Vec3& centre, float radius, const DebugColor& c) override {
    const auto p = at(centre), q = at(centre + radius * right);
    if (p && q) out->AddCircle(*p, std::hypot(q->x - p->x, q->y - p->y), colour(c), 12);
  }
  void triangle(const Vec3& a, const Vec3& b, const Vec3& c, const DebugColor& col) override {
    const auto p = at(a), q = at(b), r = at(c);
    if (p && q && r) out->AddTriangle(*p, *q, *r, colour(col));
  }
  void text(const Vec3& p, std::string_view t, const DebugColor& c) override {
    if (const auto q = at(p)) out->AddText(*q, colour(c), t.data(), t.data() + t.size());
  }
};

struct Viewer {
  scenes::Scene scene;
  std::vector<std::string> sceneNames;
  int sceneIndex = 0;
  std::array<Run, 3> runs;
  OrbitCamera camera;
  bool paused = false, stepOnce = false, sideBySide = true;
  int single = 2;  // run shown when not side by side
  float timeScale = 1.0f;
  compare::RenderOptions render;
  unsigned debugFlags = 0;  // DebugDrawFlags of the overlay
  double accumulator = 0.0;
  std::string lastSwitch = "(none yet)", message;
  // The snapshot of F5 (one per run, of this scene), empty until saved.
  std::array<std::vector<std::uint8_t>, 3> snapshot;
  double snapshotTime = 0.0;

  void load(const std::string& name) {
    scene = scenes::loadBundledScene(name);
    camera.from(scene.camera);
    for (auto& s : snapshot) s.clear();  // another scene's worlds: not restorable here
    restart();
  }
  void saveSnapshot() {
    std::size_t bytes = 0;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      snapshot[i] = runs[i].world->world().saveSnapshot();
      bytes += snapshot[i].size();
    }
    snapshotTime = runs[0].world->time();
    message = "snapshot saved at t = " + std::to_string(snapshotTime) + " s (" +
              std::to_string(bytes / 1024) + " kB)";
  }
  void loadSnapshot() {
    if (snapshot[0].empty()) {
      message = "no snapshot yet (F5 saves one)";
      return;
    }
    try {
      for (std::size_t i = 0; i < runs.size(); ++i)
        runs[i].world->world().restoreSnapshot(snapshot[i]);
      accumulator = 0.0;
      message = "snapshot of t = " + std::to_string(snapshotTime) + " s loaded";
    } catch (const Error& e) {
      message = e.what();
    }
  }
  void restart() {
    for (std::size_t i = 0; i < runs.size(); ++i) {
      runs[i] = Run{};
      runs[i].world = std::make_unique<scenes::SceneWorld>(scene, scenes::kAllModes[i]);
    }
    accumulator = 0.0;
  }
  void stepAll() {
    for (Run& r : runs) {
      const HybridStepReport& rep = r.world->step();
      r.drawList.observe(*r.world, rep);
      for (const SwitchEvent& e : rep.switches) {
        char buf[512];
        std::snprintf(
            buf, sizeof buf,
            "%s run, body %u: %s -> %s\n|p| %.4g -> %.4g kg m/s\n|L| %.4g -> %.4g kg m^2/s\n"
            "KE %.4g -> %.4g J (deformation %.3g J)\nfit rms %.3g m",
            scenes::toString(r.world->mode()), e.body.index,
            e.from == Representation::Rigid ? "rigid" : "particles",
            e.to == Representation::Rigid ? "rigid" : "particles",
            e.report.linearMomentumBefore.norm(), e.report.linearMomentumAfter.norm(),
            e.report.angularMomentumBefore.norm(), e.report.angularMomentumAfter.norm(),
            e.report.kineticEnergyBefore, e.report.kineticEnergyAfter, e.report.deformationEnergy,
            e.report.rmsFitDistance);
        lastSwitch = buf;
      }
      r.record(rep);
    }
  }
  // Viewports (x, y, w, h; GL convention) of the shown runs in a framebuffer of fw x fh.
  std::vector<std::pair<int, std::array<int, 4>>> viewports(int fw, int fh) const {
    std::vector<std::pair<int, std::array<int, 4>>> v;
    const int x0 = std::min(kPanel, fw / 2), w = std::max(1, fw - x0);
    if (sideBySide)
      for (int i = 0; i < 3; ++i)
        v.push_back({i, {x0 + i * w / 3, 0, std::max(1, w / 3 - (i < 2 ? 2 : 0)), fh}});
    else
      v.push_back({single, {x0, 0, w, fh}});
    return v;
  }
  // The shown run under framebuffer pixel (px, py from the top): its index, viewport and the
  // pixel relative to the viewport's bottom left; index -1 when none.
  struct Hit {
    int index = -1;
    std::array<int, 4> viewport{};
    double x = 0, y = 0;
  };
  Hit under(double px, double py, int fw, int fh) const {
    for (const auto& [index, vp] : viewports(fw, fh)) {
      const double gy = fh - py;
      if (px < vp[0] || px >= vp[0] + vp[2] || gy < vp[1] || gy >= vp[1] + vp[3]) continue;
      return {index, vp, px - vp[0], gy - vp[1]};
    }
    return {};
  }
  BodyId bodyAt(const Hit& h) const {
    if (h.index < 0) return {};
    return viewer::pickBody(
        runs[std::size_t(h.index)].world->world(),
        viewer::pixelRay(camera.desc(), h.viewport[2], h.viewport[3], h.x, h.y));
  }
  // Left click at framebuffer pixel (px, py from the top): switch the body under it.
  void pick(double px, double py, int fw, int fh) {
    const Hit h = under(px, py, fw, fh);
    const BodyId hit = bodyAt(h);
    if (!hit.isSet()) return;
    HybridWorld& w = runs[std::size_t(h.index)].world->world();
    const Representation to = w.representation(hit) == Representation::Rigid
                                  ? Representation::Particles
                                  : Representation::Rigid;
    try {
      w.requestSwitch(hit, to);
      message = "switch requested";
    } catch (const Error& e) {
      message = e.what();
    }
  }
  // Shift + left drag throws: grab on press, throw on release (the drag in the view plane
  // through the body's centre of mass, times kThrowGain, as a velocity change).
  struct Grab {
    int index = -1, viewportHeight = 1;
    BodyId body;
    double x = 0, y = 0;  // framebuffer pixel of the press
  } grab;
  void startThrow(double px, double py, int fw, int fh) {
    const Hit h = under(px, py, fw, fh);
    grab = {};
    const BodyId hit = bodyAt(h);
    if (!hit.isSet()) return;
    grab = {h.index, h.viewport[3], hit, px, py};
    message = "drag and release to throw";
  }
  void endThrow(double px, double py) {
    if (grab.index < 0) return;
    HybridWorld& w = runs[std::size_t(grab.index)].world->world();
    if (w.contains(grab.body)) {
      try {
        const Vec3 drag = viewer::viewPlaneDrag(camera.desc(), grab.viewportHeight, px - grab.x,
                                                py - grab.y, w.centerOfMass(grab.body));
        const Vec3 j = viewer::throwBody(w, grab.body, drag);
        char buf[128];
        std::snprintf(buf, sizeof buf, "thrown: impulse %.3g N s, dv %.3g m/s", j.norm(),
                      (viewer::kThrowGain * drag).norm());
        message = buf;
      } catch (const Error& e) {
        message = e.what();
      }
    }
    grab = {};
  }
  void panel() {
    ImGui::SetNextWindowPos(ImVec2(0, 0));
    ImGui::SetNextWindowSize(ImVec2(float(kPanel), ImGui::GetIO().DisplaySize.y));
    ImGui::Begin("Chimera", nullptr,
                 ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
    if (ImGui::BeginCombo("scene", scene.name.c_str())) {
      for (int i = 0; i < int(sceneNames.size()); ++i)
        if (ImGui::Selectable(sceneNames[std::size_t(i)].c_str(), i == sceneIndex)) {
          sceneIndex = i;
          try {
            load(sceneNames[std::size_t(i)]);
          } catch (const Error& e) {
            message = e.what();
          }
        }
      ImGui::EndCombo();
    }
    ImGui::TextWrapped("%s", scene.description.c_str());
    ImGui::Checkbox("side by side", &sideBySide);
    if (!sideBySide) ImGui::Combo("run", &single, "rigid\0particles\0hybrid\0");
    if (ImGui::Button(paused ? "play" : "pause")) paused = !paused;
    ImGui::SameLine();
    if (ImGui::Button("step")) stepOnce = true;
    ImGui::SameLine();
    if (ImGui::Button("restart")) restart();
    if (ImGui::Button("save snapshot (F5)")) saveSnapshot();
    ImGui::SameLine();
    if (ImGui::Button("load snapshot (F9)")) loadSnapshot();
    ImGui::TextWrapped("Keys: space pause, N step, R restart, F5 save / F9 load a snapshot");
    ImGui::SliderFloat("slow motion", &timeScale, 0.05f, 1.0f, "x %.2f");
    ImGui::Checkbox("cluster meshes", &render.clusterMeshes);
    ImGui::SameLine();
    ImGui::Checkbox("particle spheres", &render.clusterParticles);
    if (ImGui::CollapsingHeader("debug draw")) {
      ImGui::CheckboxFlags("shapes", &debugFlags, kDrawShapes);
      ImGui::SameLine();
      ImGui::CheckboxFlags("particles", &debugFlags, kDrawParticles);
      ImGui::SameLine();
      ImGui::CheckboxFlags("links", &debugFlags, kDrawLinks);
      ImGui::CheckboxFlags("proxies", &debugFlags, kDrawProxies);
      ImGui::SameLine();
      ImGui::CheckboxFlags("contacts", &debugFlags, kDrawContacts);
      ImGui::SameLine();
      ImGui::CheckboxFlags("joints", &debugFlags, kDrawJoints);
      ImGui::CheckboxFlags("bounds", &debugFlags, kDrawAabbs);
      ImGui::SameLine();
      ImGui::CheckboxFlags("regions", &debugFlags, kDrawRegionOfInterest);
    }
    ImGui::TextWrapped(
        "Legend: solid = rigid, light stripes = particles; tags for %d steps: P switched to "
        "particles, R to rigid, X broke",
        runs[0].drawList.markSteps);
    ImGui::Text("t = %.2f s", runs[0].world->time());
    for (Run& r : runs) {
      const scenes::Measures m = r.world->measure();
      ImGui::Separator();
      ImGui::Text("%s: %d bodies (%d particles), %u live particles",
                  scenes::toString(r.world->mode()), m.bodies, m.particleBodies, m.particles);
      ImGui::PlotLines("energy J", r.energy.data(), int(r.energy.size()), 0, nullptr, FLT_MAX,
                       FLT_MAX, ImVec2(0, 36));
      ImGui::PlotLines("|p| kg m/s", r.momentum.data(), int(r.momentum.size()), 0, nullptr, FLT_MAX,
                       FLT_MAX, ImVec2(0, 36));
      ImGui::PlotLines("step ms", r.stepMs.data(), int(r.stepMs.size()), 0, nullptr, 0.0f, FLT_MAX,
                       ImVec2(0, 36));
      ImGui::Text(
          "ledger J: switches %+.3g  rigid %+.3g  particles %+.3g  write-back %+.3g  user %+.3g",
          r.ledger.commands, r.ledger.rigidStep, r.ledger.particleStep, r.ledger.writeBack,
          r.ledger.external);
    }
    ImGui::Separator();
    ImGui::TextUnformatted("last switch:");
    ImGui::TextUnformatted(lastSwitch.c_str());
    if (!message.empty()) ImGui::TextWrapped("%s", message.c_str());
    ImGui::End();
  }
};

Viewer* gViewer = nullptr;
bool gOrbiting = false;
double gLastX = 0, gLastY = 0;

int usage(const char* why) {
  if (why) std::fprintf(stderr, "chimera-viewer: %s\n", why);
  std::fprintf(stderr,
               "usage: chimera-viewer [--scene NAME] [--frames N] [--screenshot FILE.png] "
               "[--debug-draw]\n"
               "keys: space pause, N step, R restart, F5 save a snapshot, F9 load it\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string sceneName = "drop", screenshot;
  long frames = -1;
  bool debugDraw = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--debug-draw")
      debugDraw = true;
    else if (a == "--scene" && i + 1 < argc)
      sceneName = argv[++i];
    else if (a == "--frames" && i + 1 < argc)
      frames = std::strtol(argv[++i], nullptr, 10);
    else if (a == "--screenshot" && i + 1 < argc)
      screenshot = argv[++i];
    else
      return usage(("unknown argument " + a).c_str());
  }
  Viewer viewer;
  if (debugDraw) viewer.debugFlags = kDrawAll;
  try {
    viewer.sceneNames = scenes::bundledSceneNames();
    viewer.load(sceneName);
    const auto it =
        std::find(viewer.sceneNames.begin(), viewer.sceneNames.end(), viewer.scene.name);
    viewer.sceneIndex = it == viewer.sceneNames.end() ? 0 : int(it - viewer.sceneNames.begin());
  } catch (const Error& e) {
    std::fprintf(stderr, "chimera-viewer: %s\n", e.what());
    return 1;
  }
  gViewer = &viewer;
  if (!glfwInit()) {
    std::fprintf(stderr, "chimera-viewer: cannot initialise GLFW (no display?)\n");
    return 1;
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  GLFWwindow* window = glfwCreateWindow(1560, 720, "chimera-viewer", nullptr, nullptr);
  if (!window) {
    std::fprintf(stderr, "chimera-viewer: cannot create an OpenGL 3.3 core window\n");
    glfwTerminate();
    return 1;
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(frames < 0 ? 1 : 0);
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;
  ImGui_ImplGlfw_InitForOpenGL(window, true);
  ImGui_ImplOpenGL3_Init("#version 330");
  int status = 0;
  {
    compare::Renderer renderer;
    glfwSetScrollCallback(window, [](GLFWwindow* w, double dx, double dy) {
      ImGui_ImplGlfw_ScrollCallback(w, dx, dy);
      if (!ImGui::GetIO().WantCaptureMouse)
        gViewer->camera.distance =
            std::clamp(gViewer->camera.distance * float(std::pow(0.9, dy)), 0.5f, 100.0f);
    });
    double last = glfwGetTime();
    for (long frame = 0; !glfwWindowShouldClose(window) && (frames < 0 || frame < frames);
         ++frame) {
      glfwPollEvents();
      int fw = 0, fh = 0, ww = 0, wh = 0;
      glfwGetFramebufferSize(window, &fw, &fh);
      glfwGetWindowSize(window, &ww, &wh);
      const ImGuiIO& io = ImGui::GetIO();
      double mx = 0, my = 0;
      glfwGetCursorPos(window, &mx, &my);
      if (!io.WantCaptureMouse) {
        const bool right = glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS;
        if (right && gOrbiting) {
          viewer.camera.yaw -= float(mx - gLastX) * 0.01f;
          viewer.camera.pitch =
              std::clamp(viewer.camera.pitch + float(my - gLastY) * 0.01f, -1.4f, 1.4f);
        }
        gOrbiting = right;
        if (ImGui::IsMouseClicked(ImGuiMouseButton_Left) && ww > 0) {
          if (io.KeyShift)
            viewer.startThrow(mx * fw / ww, my * fh / wh, fw, fh);
          else
            viewer.pick(mx * fw / ww, my * fh / wh, fw, fh);
        }
      }
      if (ImGui::IsMouseReleased(ImGuiMouseButton_Left) && ww > 0)
        viewer.endThrow(mx * fw / ww, my * fh / wh);
      gLastX = mx, gLastY = my;
      if (!io.WantCaptureKeyboard) {
        if (ImGui::IsKeyPressed(GLFW_KEY_SPACE)) viewer.paused = !viewer.paused;
        if (ImGui::IsKeyPressed(GLFW_KEY_N)) viewer.stepOnce = true;
        if (ImGui::IsKeyPressed(GLFW_KEY_R)) viewer.restart();
        if (ImGui::IsKeyPressed(GLFW_KEY_F5)) viewer.saveSnapshot();
        if (ImGui::IsKeyPressed(GLFW_KEY_F9)) viewer.loadSnapshot();
      }
      const double now = glfwGetTime();
      if (frames >= 0) {
        viewer.stepAll();  // one step per frame: the same pictures on every machine
      } else if (!viewer.paused) {
        viewer.accumulator += std::min(0.1, now - last) * viewer.timeScale;
        const double dt = viewer.scene.settings.fixedDt;
        for (int k = 0; k < 4 && viewer.accumulator >= dt; ++k)
          viewer.stepAll(), viewer.accumulator -= dt;
        viewer.accumulator = std::min(viewer.accumulator, dt);
      } else if (viewer.stepOnce) {
        viewer.stepAll();
      }
      viewer.stepOnce = false;
      last = now;

      const scenes::CameraDesc cam = viewer.camera.desc();
      for (const auto& [index, vp] : viewer.viewports(fw, fh)) {
        Run& run = viewer.runs[std::size_t(index)];
        run.drawList.options = viewer.render;
        renderer.draw(run.drawList.build(*run.world), vp[2], vp[3], &cam, vp[0], vp[1]);
      }
      ImGui_ImplOpenGL3_NewFrame();
      ImGui_ImplGlfw_NewFrame();
      ImGui::NewFrame();
      viewer.panel();
      // The debug-draw overlay of each shown run.
      if (viewer.debugFlags != 0) {
        const Vec3 forward = (cam.target - cam.eye).normalized();
        const Vec3 right = forward.cross(Vec3::UnitY()).normalized();
        for (const auto& [index, vp] : viewer.viewports(fw, fh)) {
          OverlayDraw d;
          d.camera = cam;
          d.vp = vp;
          d.fh = fh;
          d.sx = fw > 0 ? float(ww) / float(fw) : 1.0f;
          d.sy = fh > 0 ? float(wh) / float(fh) : 1.0f;
          d.out = ImGui::GetForegroundDrawList();
          if (right.allFinite()) d.right = right;
          viewer.runs[std::size_t(index)].world->world().debugDraw(d, viewer.debugFlags);
        }
      }
      // Tags of recent switches and fractures, as in the headless frames (drawMarks).
      for (const auto& [index, vp] : viewer.viewports(fw, fh)) {
        const compare::DrawList& list = viewer.runs[std::size_t(index)].drawList.list();
        const float sx = fw > 0 ? float(ww) / float(fw) : 1.0f,
                    sy = fh > 0 ? float(wh) / float(fh) : 1.0f;
        for (const compare::DrawItem& item : list.bodies) {
          if (item.flags == 0) continue;
          const auto p = compare::projectToPixel(
              cam, vp[2], vp[3], item.bounds.centre + Vec3(0, item.bounds.radius, 0));
          if (!p) continue;
          const bool toParticles = item.representation == Representation::Particles;
          const char* tag = (item.flags & compare::kDrawSwitched) ? (toParticles ? "P" : "R") : "X";
          const ImU32 bg =
              (item.flags & compare::kDrawSwitched)
                  ? (toParticles ? IM_COL32(250, 205, 40, 255) : IM_COL32(50, 120, 230, 255))
                  : IM_COL32(215, 40, 40, 255);
          const ImVec2 at((float(vp[0]) + p->x()) * sx - 6,
                          (float(fh - vp[1] - vp[3]) + p->y()) * sy - 18);
          ImDrawList* d = ImGui::GetForegroundDrawList();
          d->AddRectFilled(at, ImVec2(at.x + 13, at.y + 16), bg);
          d->AddText(ImVec2(at.x + 3, at.y + 1),
                     toParticles && (item.flags & compare::kDrawSwitched)
                         ? IM_COL32(20, 20, 20, 255)
                         : IM_COL32(255, 255, 255, 255),
                     tag);
        }
      }
      ImGui::Render();
      glViewport(0, 0, fw, fh);
      glClearColor(0.1f, 0.1f, 0.12f, 1.0f);
      glScissor(0, 0, std::min(kPanel, fw / 2), fh);
      glEnable(GL_SCISSOR_TEST);
      glClear(GL_COLOR_BUFFER_BIT);
      glDisable(GL_SCISSOR_TEST);
      ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
      if (!screenshot.empty() && frames >= 0 && frame == frames - 1) {
        compare::Image shot(fw, fh);
        std::vector<unsigned char> rgb(std::size_t(fw) * fh * 3);
        glPixelStorei(GL_PACK_ALIGNMENT, 1);
        glReadPixels(0, 0, fw, fh, GL_RGB, GL_UNSIGNED_BYTE, rgb.data());
        for (int y = 0; y < fh; ++y)
          std::copy_n(&rgb[std::size_t(fh - 1 - y) * fw * 3], std::size_t(fw) * 3,
                      &shot.pixels[std::size_t(y) * fw * 3]);
        try {
          compare::writePng(shot, screenshot);
        } catch (const Error& e) {
          std::fprintf(stderr, "chimera-viewer: %s\n", e.what());
          status = 1;
        }
      }
      glfwSwapBuffers(window);
    }
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(window);
  glfwTerminate();
  return status;
}
