#pragma once
// Shared pieces of the `chimera` Python extension (hybrid/python/README.md): the world
// wrappers the bound methods go through, the particle view, and the conversions between
// Chimera's value types and numpy arrays.

#include <chimera/hybrid/hybrid.h>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace chimera::python {

namespace py = pybind11;

/// Rows of n x 3 float32 arrays (particle positions, mesh vertices, rope points).
using Points = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;

/// Quaternion <-> numpy (w, x, y, z).
py::array_t<float> quatToArray(const Quat& q);
Quat quatFromArray(const py::array_t<float, py::array::c_style | py::array::forcecast>& a,
                   const char* field);

/// n x 3 rows -> vectors (and back, as a new array).
std::vector<Vec3> toVectors(const Points& p);
py::array_t<float> toArray(std::span<const Vec3> v);

/// Marks a world busy while a step runs with the GIL released, so that a call from another
/// Python thread meanwhile raises chimera.Error instead of racing with the step (the worlds are
/// not thread-safe).
class BusyFlag {
 public:
  /// Throws chimera::Error when a step is running.
  void check(const char* what) const;
  /// Marks the world busy for the lifetime of the returned guard (throws when already busy).
  struct Guard {
    std::atomic<bool>* flag;
    ~Guard() { flag->store(false); }
  };
  Guard enter(const char* what);

 private:
  std::atomic<bool> busy_{false};
};

/// A HybridWorld as Python holds it: owned, or the world of a SceneWorld (kept alive by
/// `owner`), with the busy flag of its owner.
struct PyHybridWorld {
  std::unique_ptr<HybridWorld> owned;
  HybridWorld* world = nullptr;
  std::shared_ptr<BusyFlag> busy;
  py::object owner;
  /// The world, after checking no step runs in another thread.
  HybridWorld& get(const char* what = "HybridWorld") const {
    busy->check(what);
    return *world;
  }
};

/// A pbd::ParticleWorld as Python holds it, with a structure version of its own: the wrapper
/// advances it on every add_group / remove_group (the only calls that move its storage).
struct PyParticleWorld {
  std::unique_ptr<pbd::ParticleWorld> world;
  std::uint64_t version = 0;
  std::shared_ptr<BusyFlag> busy = std::make_shared<BusyFlag>();
  pbd::ParticleWorld& get(const char* what = "ParticleWorld") const {
    busy->check(what);
    return *world;
  }
};

/// A read-only view of particle data (positions or velocities) that lives in a world's
/// storage. It copies nothing when made; every access checks the world's structure version and
/// raises chimera.Error once the storage may have moved (hybrid/python/README.md, "Particle
/// views").
class ParticleView {
 public:
  ParticleView(py::object owner, std::function<std::span<const Vec3>()> fetch,
               std::function<std::uint64_t()> version, std::string what);
  /// The data now; throws chimera::Error when the structure changed since the view was made.
  std::span<const Vec3> data() const;
  /// A zero-copy read-only array over the data, valid only until the caller returns to Python
  /// code that could change the world (used inside single accesses, never handed out).
  py::array borrowed(py::handle base) const;
  bool valid() const;
  std::uint64_t version() const { return version_; }
  const std::string& what() const { return what_; }

 private:
  py::object owner_;  // keeps the world object alive
  std::function<std::span<const Vec3>()> fetch_;
  std::function<std::uint64_t()> currentVersion_;
  std::uint64_t version_;
  std::string what_;
};

/// A ParticleView of `self` (a Python object holding the world wrapper W) over the span
/// `fetch(w, id)` returns, checked against `version(w)`. Fetches once now, so a stale id is
/// refused when the view is asked for.
template <class W, class Id, class Fetch, class Version>
ParticleView makeView(py::object self, Id id, Fetch fetch, Version version, const char* what) {
  const W* w = &self.cast<const W&>();
  fetch(*w, id);
  return ParticleView(
      self, [w, id, fetch] { return fetch(*w, id); }, [w, version] { return version(*w); }, what);
}

void bindTypes(py::module_& m);
void bindParticleView(py::module_& m);
void bindParticleWorld(py::module_& m);
void bindHybridWorld(py::module_& m);
void bindScenes(py::module_& m);

}  // namespace chimera::python
