// Shared by every binding file and included first. Bindings only convert
// types, check shapes and release the GIL; physics lives in cpp/.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <initializer_list>
#include <string>
#include <vector>

namespace py = pybind11;

namespace rsolc_py {

// Shape as "(a, b)" for error messages.
inline std::string shape_string(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// A C-contiguous view of `obj` as T. Raises TypeError for another dtype and
// ValueError for another shape; `shape` holds -1 for a free dimension and
// `expected` spells the expected shape, e.g. "(N, 3)". A non-contiguous
// array is copied; a contiguous one is used in place.
template <class T>
py::array_t<T, py::array::c_style> array_arg(const py::handle& obj, const char* name,
                                             std::initializer_list<py::ssize_t> shape,
                                             const char* expected) {
  if (!py::isinstance<py::array>(obj))
    throw py::type_error(std::string(name) + " must be a numpy array of " +
                         py::str(py::dtype::of<T>()).cast<std::string>() + " with shape " +
                         expected);
  auto a = py::reinterpret_borrow<py::array>(obj);
  if (!a.dtype().is(py::dtype::of<T>()))
    throw py::type_error(std::string(name) + " must have dtype " +
                         py::str(py::dtype::of<T>()).cast<std::string>() + ", got " +
                         py::str(a.dtype()).cast<std::string>());
  bool ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
  if (ok) {
    py::ssize_t i = 0;
    for (py::ssize_t want : shape) {
      if (want >= 0 && a.shape(i) != want) ok = false;
      ++i;
    }
  }
  if (!ok)
    throw py::value_error(std::string(name) + " must have shape " + expected + ", got " +
                          shape_string(a));
  return py::array_t<T, py::array::c_style>::ensure(a);
}

// The number of dimensions of an array argument (TypeError if not an array).
inline py::ssize_t ndim_of(const py::handle& obj, const char* name) {
  if (!py::isinstance<py::array>(obj))
    throw py::type_error(std::string(name) + " must be a numpy array");
  return py::reinterpret_borrow<py::array>(obj).ndim();
}

inline void require_dim(bool ok, const std::string& message) {
  if (!ok) throw py::value_error(message);
}

template <class T>
py::array_t<T> empty(std::vector<py::ssize_t> shape) {
  return py::array_t<T>(shape);
}

void bind_attitude(py::module_& m);
void bind_brdf(py::module_& m);
void bind_lightcurve(py::module_& m);
void bind_mesh(py::module_& m);
void bind_nn(py::module_& m);
void bind_noise(py::module_& m);
void bind_optimize(py::module_& m);
void bind_radiometry(py::module_& m);
void bind_visibility(py::module_& m);

}  // namespace rsolc_py
