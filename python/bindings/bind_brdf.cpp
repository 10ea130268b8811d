#include "bindings.hpp"

#include "rsolc/brdf.hpp"

namespace rsolc_py {

void bind_brdf(py::module_& m) {
  m.def(
      "fresnel_reflectance",
      [](const py::object& cos_beta, double n, double k) {
        auto c = array_arg<double>(cos_beta, "cos_beta", {-1}, "(N,)");
        auto out = empty<double>({c.shape(0)});
        const double* in = c.data();
        double* o = out.mutable_data();
        const auto len = static_cast<std::size_t>(c.shape(0));
        {
          py::gil_scoped_release release;
          for (std::size_t i = 0; i < len; ++i) o[i] = rsolc::fresnel_reflectance(in[i], n, k);
        }
        return out;
      },
      py::arg("cos_beta"), py::arg("n"), py::arg("k"));

  m.def(
      "beard_maxwell",
      [](const py::object& params, const py::object& normals, const py::object& sun,
         const py::object& observer, int threads) {
        auto p = array_arg<double>(params, "params", {8}, "(8,)");
        auto s = array_arg<double>(sun, "sun", {-1, 3}, "(N, 3)");
        const py::ssize_t n = s.shape(0);
        auto o = array_arg<double>(observer, "observer", {n, 3}, "(N, 3) like sun");
        auto nr = ndim_of(normals, "normals") == 1
                      ? array_arg<double>(normals, "normals", {3}, "(3,) or (N, 3)")
                      : array_arg<double>(normals, "normals", {n, 3}, "(3,) or (N, 3)");
        rsolc::ConstMatrixView nv{nr.data(), static_cast<std::size_t>(n), 3,
                                  nr.ndim() == 1 ? std::size_t{0} : std::size_t{3}};
        auto out = empty<double>({n});
        const auto bm = rsolc::BeardMaxwell::from_array(p.data());
        const double* sp = s.data();
        const double* op = o.data();
        double* outp = out.mutable_data();
        {
          py::gil_scoped_release release;
          rsolc::beard_maxwell_batch(bm, nv, sp, op, static_cast<std::size_t>(n), outp, threads);
        }
        return out;
      },
      py::arg("params"), py::arg("normals"), py::arg("sun"), py::arg("observer"),
      py::arg("threads") = 0);

  m.def(
      "brdf_residual",
      [](const py::object& params, const py::object& sun, const py::object& observer,
         const py::object& measured, const py::object& weights, bool log_space, int threads) {
        auto p = array_arg<double>(params, "params", {-1, 8}, "(P, 8)");
        auto s = array_arg<double>(sun, "sun", {-1, 3}, "(N, 3)");
        const py::ssize_t n = s.shape(0);
        auto o = array_arg<double>(observer, "observer", {n, 3}, "(N, 3) like sun");
        auto meas = array_arg<double>(measured, "measured", {n}, "(N,) like sun");
        py::array_t<double, py::array::c_style> w;
        if (!weights.is_none()) w = array_arg<double>(weights, "weights", {n}, "(N,) like sun");
        const double* wp = weights.is_none() ? nullptr : w.data();
        auto out = empty<double>({p.shape(0)});
        const double *pp = p.data(), *sp = s.data(), *op = o.data(), *mp = meas.data();
        double* outp = out.mutable_data();
        const auto sets = static_cast<std::size_t>(p.shape(0));
        {
          py::gil_scoped_release release;
          rsolc::brdf_residual(pp, sets, sp, op, mp, wp, static_cast<std::size_t>(n),
                               log_space ? rsolc::ResidualSpace::log : rsolc::ResidualSpace::linear,
                               outp, threads);
        }
        return out;
      },
      py::arg("params"), py::arg("sun"), py::arg("observer"), py::arg("measured"),
      py::arg("weights") = py::none(), py::arg("log_space") = false, py::arg("threads") = 0);
}

}  // namespace rsolc_py
