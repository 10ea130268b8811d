#include "bindings.hpp"

#include "rsolc/mesh.hpp"
#include "rsolc/parallel.hpp"
#include "rsolc/types.hpp"

PYBIND11_MODULE(_core, m) {
  m.doc() = "rsolc's private native engine. Use the rsolc package instead.";
  m.attr("__version__") = RSOLC_VERSION;
  py::register_exception<rsolc::InvalidArgument>(m, "InvalidArgument", PyExc_ValueError);
  py::register_exception<rsolc::MeshError>(m, "MeshError", PyExc_ValueError);
  m.def("default_threads", &rsolc::default_threads, "Threads used when a call passes threads=0.");
  rsolc_py::bind_attitude(m);
  rsolc_py::bind_brdf(m);
  rsolc_py::bind_lightcurve(m);
  rsolc_py::bind_mesh(m);
  rsolc_py::bind_nn(m);
  rsolc_py::bind_noise(m);
  rsolc_py::bind_optimize(m);
  rsolc_py::bind_radiometry(m);
  rsolc_py::bind_visibility(m);
}
