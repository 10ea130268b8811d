#include "bindings.hpp"

#include "rsolc/optimize.hpp"

namespace rsolc_py {

namespace {
py::dict as_dict(const rsolc::RefineResult& r) {
  py::dict out;
  out["x"] = py::array_t<double>(static_cast<py::ssize_t>(r.x.size()), r.x.data());
  out["value"] = r.value;
  out["evaluations"] = r.evaluations;
  out["status"] = r.status;
  return out;
}

std::vector<double> vec8(const py::object& a, const char* name) {
  auto v = array_arg<double>(a, name, {8}, "(8,)");
  return {v.data(), v.data() + 8};
}
}  // namespace

void bind_optimize(py::module_& m) {
  m.def(
      "refine_beard_maxwell",
      [](const py::object& x0, const py::object& lower, const py::object& upper,
         const py::object& sun, const py::object& observer, const py::object& measured,
         const py::object& weights, bool log_space, double xtol_rel, double ftol_rel,
         int max_evaluations, const std::vector<bool>& log_scale, unsigned long seed) {
        const auto start = vec8(x0, "x0"), lo = vec8(lower, "lower"), hi = vec8(upper, "upper");
        auto s = array_arg<double>(sun, "sun", {-1, 3}, "(N, 3)");
        const py::ssize_t n = s.shape(0);
        auto o = array_arg<double>(observer, "observer", {n, 3}, "(N, 3) like sun");
        auto meas = array_arg<double>(measured, "measured", {n}, "(N,) like sun");
        py::array_t<double, py::array::c_style> w;
        if (!weights.is_none()) w = array_arg<double>(weights, "weights", {n}, "(N,) like sun");
        const double* wp = weights.is_none() ? nullptr : w.data();
        rsolc::RefineOptions opts;
        opts.xtol_rel = xtol_rel;
        opts.ftol_rel = ftol_rel;
        opts.max_evaluations = max_evaluations;
        opts.seed = seed;
        rsolc::RefineResult r;
        const double *sp = s.data(), *op = o.data(), *mp = meas.data();
        {
          py::gil_scoped_release release;
          r = rsolc::refine_beard_maxwell(
              start, lo, hi, sp, op, mp, wp, static_cast<std::size_t>(n),
              log_space ? rsolc::ResidualSpace::log : rsolc::ResidualSpace::linear, opts,
              log_scale);
        }
        return as_dict(r);
      },
      py::arg("x0"), py::arg("lower"), py::arg("upper"), py::arg("sun"), py::arg("observer"),
      py::arg("measured"), py::arg("weights") = py::none(), py::arg("log_space") = false,
      py::arg("xtol_rel") = 1e-8, py::arg("ftol_rel") = 1e-12, py::arg("max_evaluations") = 20000,
      py::arg("log_scale") = std::vector<bool>{}, py::arg("seed") = 0);

  m.def(
      "refine_praxis",
      [](const py::function& f, const py::object& x0, const py::object& lower,
         const py::object& upper, double xtol_rel, double ftol_rel, int max_evaluations,
         unsigned long seed) {
        auto a = array_arg<double>(x0, "x0", {-1}, "(D,)");
        const py::ssize_t d = a.shape(0);
        auto lo = array_arg<double>(lower, "lower", {d}, "(D,) like x0");
        auto hi = array_arg<double>(upper, "upper", {d}, "(D,) like x0");
        rsolc::RefineOptions opts;
        opts.xtol_rel = xtol_rel;
        opts.ftol_rel = ftol_rel;
        opts.max_evaluations = max_evaluations;
        opts.seed = seed;
        // The objective is Python: called with the GIL held (no release here).
        auto objective = [&](const double* x) {
          py::array_t<double> arg(d, x);
          return f(arg).cast<double>();
        };
        const rsolc::RefineResult r =
            rsolc::refine_praxis(objective, {a.data(), a.data() + d}, {lo.data(), lo.data() + d},
                                 {hi.data(), hi.data() + d}, opts);
        return as_dict(r);
      },
      py::arg("f"), py::arg("x0"), py::arg("lower"), py::arg("upper"), py::arg("xtol_rel") = 1e-8,
      py::arg("ftol_rel") = 1e-12, py::arg("max_evaluations") = 20000, py::arg("seed") = 0);
}

}  // namespace rsolc_py
