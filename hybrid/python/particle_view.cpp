// ParticleView: particle data read in place from a world's storage, checked against the
// world's structure version at every access, so a view used after a switch, a fracture or a
// creation raises chimera.Error instead of reading freed memory. Arrays it hands out are
// copies (numpy cannot revoke an array's pointer; README.md, "Particle views").
#include "bindings.h"

#include <utility>

namespace chimera::python {

ParticleView::ParticleView(py::object owner, std::function<std::span<const Vec3>()> fetch,
                           std::function<std::uint64_t()> version, std::string what)
    : owner_(std::move(owner)),
      fetch_(std::move(fetch)),
      currentVersion_(std::move(version)),
      version_(currentVersion_()),
      what_(std::move(what)) {}

bool ParticleView::valid() const {
  return currentVersion_() == version_;
}

std::span<const Vec3> ParticleView::data() const {
  const std::uint64_t now = currentVersion_();
  if (now != version_)
    throw Error("ParticleView of " + what_ + " is stale: the world's structure changed (version " +
                std::to_string(version_) + " -> " + std::to_string(now) +
                ", a body or rope was created, destroyed, switched or fractured); ask the world "
                "for a new view");
  return fetch_();
}

py::array ParticleView::borrowed(py::handle base) const {
  static_assert(sizeof(Vec3) == 3 * sizeof(float), "Vec3 must be three packed floats");
  const std::span<const Vec3> d = data();
  py::array_t<float> a({py::ssize_t(d.size()), py::ssize_t(3)},
                       {py::ssize_t(sizeof(Vec3)), py::ssize_t(sizeof(float))},
                       d.empty() ? nullptr : d.data()->data(), base);
  a.attr("setflags")(py::arg("write") = false);  // the world owns the data
  return a;
}

void bindParticleView(py::module_& m) {
  py::class_<ParticleView>(m, "ParticleView", R"doc(
Read-only particle data (n x 3 float32: positions in m, or velocities in m/s) of a body, rope
or particle group, read in place from the world's storage: making a view copies nothing, and
indexing reads the live values (after a step, the same view shows the new positions).

Every access checks the world's structure version (HybridWorld.structure_version) and raises
chimera.Error once a body or rope was created, destroyed, switched or fractured (the storage may
have moved): ask the world for a new view then. Arrays handed out (numpy.asarray(view),
view.copy(), the result of view[...]) are copies, safe to keep forever.)doc")
      .def_property_readonly("valid", &ParticleView::valid,
                             "False once the world's structure changed (every access raises).")
      .def_property_readonly("version", &ParticleView::version,
                             "The world's structure version the view was made at.")
      .def_property_readonly(
          "shape", [](const ParticleView& v) { return py::make_tuple(v.data().size(), 3); },
          "(n, 3); raises chimera.Error when stale.")
      .def_property_readonly("dtype", [](const ParticleView&) { return py::dtype::of<float>(); })
      .def_property_readonly("ndim", [](const ParticleView&) { return 2; })
      .def("__len__", [](const ParticleView& v) { return v.data().size(); })
      .def(
          "__getitem__",
          [](py::object self, py::object key) {
            const ParticleView& v = self.cast<const ParticleView&>();
            py::object item = v.borrowed(self).attr("__getitem__")(key);
            // A slice of the borrowed array would still point into the world: copy it (a
            // numpy scalar is a value already).
            return py::isinstance<py::array>(item) ? item.attr("copy")() : item;
          },
          "numpy indexing on the live data; returns a copy. Raises chimera.Error when stale.")
      .def(
          "copy",
          [](py::object self) {
            return self.cast<const ParticleView&>().borrowed(self).attr("copy")();
          },
          "The data now, as a new (n, 3) float32 array. Raises chimera.Error when stale.")
      .def(
          "__array__",
          [](py::object self, py::object dtype, py::object /*copy*/) {
            py::object a = self.cast<const ParticleView&>().borrowed(self).attr("copy")();
            if (!dtype.is_none()) a = a.attr("astype")(dtype);
            return a;
          },
          py::arg("dtype") = py::none(), py::arg("copy") = py::none(),
          "numpy.asarray(view): a copy of the data now. Raises chimera.Error when stale.")
      .def("__repr__", [](const ParticleView& v) {
        return "<chimera.ParticleView of " + v.what() + (v.valid() ? "" : " (stale)") + ">";
      });
}

}  // namespace chimera::python
