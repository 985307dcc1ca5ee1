// The `chimera` Python extension: module entry, chimera.Error, and the conversions shared by
// the binding files (bind_*.cpp). Design and choices: hybrid/python/README.md.
#include "bindings.h"

#include <cmath>

namespace chimera::python {

py::array_t<float> quatToArray(const Quat& q) {
  py::array_t<float> a(4);
  auto r = a.mutable_unchecked<1>();
  r(0) = q.w();
  r(1) = q.x();
  r(2) = q.y();
  r(3) = q.z();
  return a;
}

Quat quatFromArray(const py::array_t<float, py::array::c_style | py::array::forcecast>& a,
                   const char* field) {
  if (a.ndim() != 1 || a.shape(0) != 4)
    throw Error(std::string(field) + " must be 4 numbers (w, x, y, z)");
  const float* d = a.data();
  return Quat(d[0], d[1], d[2], d[3]);
}

std::vector<Vec3> toVectors(const Points& p) {
  std::vector<Vec3> v(std::size_t(p.rows()));
  for (Eigen::Index i = 0; i < p.rows(); ++i) v[std::size_t(i)] = p.row(i).transpose();
  return v;
}

py::array_t<float> toArray(std::span<const Vec3> v) {
  py::array_t<float> a({py::ssize_t(v.size()), py::ssize_t(3)});
  auto r = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < v.size(); ++i)
    for (int k = 0; k < 3; ++k) r(py::ssize_t(i), k) = v[i][k];
  return a;
}

void BusyFlag::check(const char* what) const {
  if (busy_.load())
    throw Error(std::string(what) +
                ": a step is running in another thread (the world is not thread-safe)");
}

BusyFlag::Guard BusyFlag::enter(const char* what) {
  bool expected = false;
  if (!busy_.compare_exchange_strong(expected, true))
    throw Error(std::string(what) +
                ": a step is running in another thread (the world is not thread-safe)");
  return Guard{&busy_};
}

}  // namespace chimera::python

PYBIND11_MODULE(_chimera, m) {
  using namespace chimera::python;
  m.doc() = R"doc(Chimera: every body a Bullet rigid body or an XPBD particle cluster, switching at
runtime (HybridWorld); the particle solver alone (ParticleWorld); the bundled scenes and the
comparison runner (load_scene, SceneWorld, compare). Vectors are float32 numpy arrays, poses
have a position and a (w, x, y, z) orientation. Bad input raises chimera.Error (a ValueError)
with the C++ message, the world unchanged.)doc";
  py::register_exception<chimera::Error>(m, "Error", PyExc_ValueError);
  bindTypes(m);
  bindParticleView(m);
  bindParticleWorld(m);
  bindHybridWorld(m);
  bindScenes(m);
}
