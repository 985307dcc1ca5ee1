// The demos' scenes library and comparison runner: load_scene / parse_scene, SceneWorld in each
// mode, and compare(), whose timeline columns and summary are the ones timeline.csv and
// summary.json hold (report_files.h computes both; nothing is recomputed here).
#include "bindings.h"
#include "comparison.h"
#include "report_files.h"
#include "scene.h"
#include "scene_world.h"

namespace chimera::python {
namespace {

using namespace scenes;

struct PySceneWorld {
  std::unique_ptr<SceneWorld> scene;
  std::shared_ptr<BusyFlag> busy = std::make_shared<BusyFlag>();
  SceneWorld& get(const char* what = "SceneWorld") const {
    busy->check(what);
    return *scene;
  }
};

// The comparison and its timeline as numpy arrays (made once, on first use).
struct PyComparison {
  compare::Comparison c;
};

py::dict timelineArrays(const compare::RunResult& r) {
  const std::vector<std::string>& columns = compare::timelineColumns();
  py::dict out;
  for (std::size_t k = 1; k < columns.size(); ++k) {
    py::array_t<double> a(py::ssize_t(r.timeline.size()));
    auto w = a.mutable_unchecked<1>();
    for (std::size_t i = 0; i < r.timeline.size(); ++i)
      w(py::ssize_t(i)) = compare::timelineValue(k, r.timeline[i]);
    out[py::str(columns[k])] = a;
  }
  return out;
}

py::array imageArray(const compare::Image& im) {
  py::array_t<std::uint8_t> a({im.height, im.width, 3});
  std::copy(im.pixels.begin(), im.pixels.end(), a.mutable_data());
  return a;
}

}  // namespace

void bindScenes(py::module_& m) {
  py::enum_<Mode>(m, "Mode", "Which representation a scene run uses.")
      .value("Rigid", Mode::Rigid, "Every body rigid, no policies.")
      .value("Particles", Mode::Particles,
             "Every body particles, no policies (bodies a rope is pinned to stay rigid).")
      .value("Hybrid", Mode::Hybrid,
             "As the scene declares: initial representations and policies.");

  py::class_<Measures>(m, "Measures", "Totals over the whole world at one instant.")
      .def_readonly("kinetic", &Measures::kinetic, "J.")
      .def_readonly("potential", &Measures::potential, "J, -m g . x, zero at the origin.")
      .def_readonly("momentum", &Measures::momentum, "kg m/s.")
      .def_readonly("angular_momentum", &Measures::angularMomentum, "kg m^2/s about the origin.")
      .def_readonly("penetration", &Measures::penetration, "Deepest point below a static plane, m.")
      .def_readonly("particles", &Measures::particles)
      .def_readonly("bodies", &Measures::bodies)
      .def_readonly("rigid_bodies", &Measures::rigidBodies)
      .def_readonly("particle_bodies", &Measures::particleBodies)
      .def("energy", &Measures::energy, "kinetic + potential, J.");

  py::class_<StaticDesc> sd(m, "StaticDesc", "Static geometry of a scene: a plane or a box.");
  py::enum_<StaticDesc::Type>(sd, "Type")
      .value("Plane", StaticDesc::Type::Plane)
      .value("Box", StaticDesc::Type::Box);
  sd.def(py::init<>())
      .def_readwrite("type", &StaticDesc::type)
      .def_readwrite("normal", &StaticDesc::normal)
      .def_readwrite("offset", &StaticDesc::offset)
      .def_readwrite("half_extents", &StaticDesc::halfExtents)
      .def_readwrite("pose", &StaticDesc::pose)
      .def_readwrite("material", &StaticDesc::material);
  py::class_<BodyDesc>(m, "BodyDesc", "A body (or a grid of identical bodies) of a scene.")
      .def(py::init<>())
      .def_readwrite("name", &BodyDesc::name)
      .def_readwrite("definition", &BodyDesc::def, "What the hybrid run uses.")
      .def_readwrite("grid_count", &BodyDesc::gridCount)
      .def_readwrite("grid_spacing", &BodyDesc::gridSpacing)
      .def_readwrite("row_offset", &BodyDesc::rowOffset)
      .def_readwrite("color", &BodyDesc::color);
  py::class_<RopeDesc>(m, "RopeDesc", "A rope of a scene between two points.")
      .def(py::init<>())
      .def_readwrite("start", &RopeDesc::from)
      .def_readwrite("end", &RopeDesc::to)
      .def_readwrite("segments", &RopeDesc::segments)
      .def_readwrite("mass", &RopeDesc::mass)
      .def_readwrite("radius", &RopeDesc::radius)
      .def_readwrite("compliance", &RopeDesc::compliance)
      .def_readwrite("material", &RopeDesc::material)
      .def_readwrite("start_body", &RopeDesc::startBody)
      .def_readwrite("end_body", &RopeDesc::endBody);
  py::class_<RegionDesc>(m, "RegionDesc", "A region of interest moving from `start` to `end`.")
      .def(py::init<>())
      .def_readwrite("start", &RegionDesc::from)
      .def_readwrite("end", &RegionDesc::to)
      .def_readwrite("radius", &RegionDesc::radius);
  py::class_<CameraDesc>(m, "CameraDesc")
      .def(py::init<>())
      .def_readwrite("eye", &CameraDesc::eye)
      .def_readwrite("target", &CameraDesc::target)
      .def_readwrite("fov_degrees", &CameraDesc::fovDegrees);
  py::class_<Scene>(m, "Scene",
                    "A scene: one description from which every representation is built. List "
                    "fields are copies on read: assign whole lists.")
      .def(py::init<>())
      .def_readwrite("name", &Scene::name)
      .def_readwrite("description", &Scene::description)
      .def_readwrite("source", &Scene::source)
      .def_readwrite("seconds", &Scene::seconds, "Default duration of a comparison, s.")
      .def_readwrite("settings", &Scene::settings)
      .def_readwrite("statics", &Scene::statics)
      .def_readwrite("bodies", &Scene::bodies)
      .def_readwrite("ropes", &Scene::ropes)
      .def_readwrite("region", &Scene::region)
      .def_readwrite("camera", &Scene::camera);

  m.def("parse_scene", &parseScene, py::arg("text"), py::arg("source") = "<string>",
        "Parses a scene from JSON text; chimera.Error '<source>: <field>: <reason>' when invalid.");
  m.def(
      "load_scene_file", [](const std::string& f) { return loadScene(f); }, py::arg("path"),
      "Reads and parses a scene file.");
  m.def("load_bundled_scene", &loadBundledScene, py::arg("name_or_path"),
        "A bundled scene by name, or a file when the argument ends in .json.");
  m.def(
      "bundled_scenes_directory", [] { return bundledScenesDirectory().string(); },
      "The bundled scenes' folder (CHIMERA_SCENES_DIR when set).");
  m.def("bundled_scene_names", &bundledSceneNames, "Names of the bundled scenes, sorted.");

  py::class_<PySceneWorld>(m, "SceneWorld", R"doc(
A scene built into a HybridWorld in one mode, stepped with its moving region of interest and
measured. `world` is its HybridWorld (all queries; step through SceneWorld.step so the region
moves).)doc")
      .def(py::init([](const Scene& s, Mode mode) {
             PySceneWorld w;
             w.scene = std::make_unique<SceneWorld>(s, mode);
             return w;
           }),
           py::arg("scene"), py::arg("mode"),
           "Builds the world; chimera.Error 'bodies[i] (name): reason' when refused.")
      .def(
          "step",
          [](PySceneWorld& w) {
            const auto guard = w.busy->enter("SceneWorld.step");
            w.scene->step();
          },
          py::call_guard<py::gil_scoped_release>(),
          "Moves the region to the current time, then steps the world once (GIL released). "
          "The report: world.last_report().")
      .def_property_readonly(
          "world",
          [](py::object self) {
            PySceneWorld& s = self.cast<PySceneWorld&>();
            PyHybridWorld w;
            w.world = &s.get().world();
            w.busy = s.busy;
            w.owner = self;
            return w;
          },
          "The HybridWorld (it keeps the SceneWorld alive).")
      .def_property_readonly("scene", [](const PySceneWorld& w) { return w.get().scene(); })
      .def_property_readonly("mode", [](const PySceneWorld& w) { return w.get().mode(); })
      .def_property_readonly(
          "time", [](const PySceneWorld& w) { return w.get().time(); }, "Simulated time, s.")
      .def("ropes", [](const PySceneWorld& w) { return w.get().ropes(); })
      .def("color", [](const PySceneWorld& w, BodyId id) { return w.get().color(id); })
      .def(
          "measure", [](const PySceneWorld& w) { return w.get().measure(); }, "Totals now.");

  py::class_<PyComparison>(m, "Comparison", R"doc(
A comparison: the scene run in every mode (rigid, particles, hybrid) for the same time.
timeline[mode][column] is a float64 array per timeline.csv column (one entry per step),
summary is summary.json as a dict, table the table chimera-demo prints.)doc")
      .def_property_readonly("scene", [](const PyComparison& c) { return c.c.scene; })
      .def_property_readonly("seconds", [](const PyComparison& c) { return c.c.seconds; })
      .def_property_readonly("steps", [](const PyComparison& c) { return c.c.steps; })
      .def_property_readonly("frame_times", [](const PyComparison& c) { return c.c.frameTimes; })
      .def_property_readonly("render_note", [](const PyComparison& c) { return c.c.renderNote; })
      .def_property_readonly(
          "columns", [](const PyComparison&) { return compare::timelineColumns(); },
          "timeline.csv's header: 'run' (the dict key here) then the numeric columns.")
      .def_property_readonly(
          "timeline",
          [](const PyComparison& c) {
            py::dict out;
            for (const compare::RunResult& r : c.c.runs) out[toString(r.mode)] = timelineArrays(r);
            return out;
          },
          "{'rigid': {column: array}, 'particles': ..., 'hybrid': ...}.")
      .def_property_readonly(
          "summary",
          [](const PyComparison& c) {
            return py::module_::import("json").attr("loads")(compare::summaryJson(c.c));
          },
          "summary.json as a dict.")
      .def_property_readonly(
          "frames",
          [](const PyComparison& c) {
            py::dict out;
            for (const compare::RunResult& r : c.c.runs) {
              py::list l;
              for (const compare::Image& im : r.frames) l.append(imageArray(im));
              out[toString(r.mode)] = l;
            }
            return out;
          },
          "Rendered tiles per mode (height x width x 3 uint8), when render=True.")
      .def_property_readonly("table",
                             [](const PyComparison& c) { return compare::formatTable(c.c); })
      .def(
          "write_report",
          [](const PyComparison& c, const std::string& dir) {
            std::vector<std::string> files;
            for (const auto& f : compare::writeReport(c.c, dir)) files.push_back(f.string());
            return files;
          },
          py::arg("directory"),
          "Writes summary.json, timeline.csv, plots and frames, as chimera-demo compare does.");

  m.def(
      "compare_scene",
      [](const Scene& s, double seconds, bool render, int frameCount, int tileWidth, int tileHeight,
         bool clusterSpheres) {
        compare::CompareOptions o;
        o.seconds = seconds;
        o.render = render;
        o.frameCount = frameCount;
        o.tileWidth = tileWidth;
        o.tileHeight = tileHeight;
        o.clusterSpheres = clusterSpheres;
        PyComparison out;
        {
          py::gil_scoped_release release;
          out.c = compare::runComparison(s, o);
        }
        return out;
      },
      py::arg("scene"), py::arg("seconds") = 0.0, py::arg("render") = false,
      py::arg("frame_count") = 4, py::arg("tile_width") = 480, py::arg("tile_height") = 360,
      py::arg("cluster_spheres") = false,
      "Runs the scene in every mode (seconds <= 0: the scene's own); the GIL is released.");
}

}  // namespace chimera::python
