#include "bindings.hpp"

#include "rsolc/attitude.hpp"

namespace rsolc_py {

namespace {
rsolc::Vec3 vec3(const py::object& a, const char* name) {
  auto v = array_arg<double>(a, name, {3}, "(3,)");
  return {v.data()[0], v.data()[1], v.data()[2]};
}
}  // namespace

void bind_attitude(py::module_& m) {
  m.def(
      "maneuver_rate_angle",
      [](const std::string& kind, const py::object& t, double omega0_rad_s, double half_life_s,
         double period_s, double alpha_rad_s2, double duration_s) {
        rsolc::Maneuver man;
        man.kind = rsolc::maneuver_kind_from_name(kind);
        man.omega0_rad_s = omega0_rad_s;
        man.half_life_s = half_life_s;
        man.period_s = period_s;
        man.alpha_rad_s2 = alpha_rad_s2;
        man.duration_s = duration_s;
        man.validate();
        auto tt = array_arg<double>(t, "t", {-1}, "(T,)");
        auto rate = empty<double>({tt.shape(0)});
        auto angle = empty<double>({tt.shape(0)});
        for (py::ssize_t i = 0; i < tt.shape(0); ++i) {
          rate.mutable_data()[i] = man.rate(tt.data()[i]);
          angle.mutable_data()[i] = man.angle(tt.data()[i]);
        }
        return py::make_tuple(rate, angle);
      },
      py::arg("kind"), py::arg("t"), py::arg("omega0_rad_s"), py::arg("half_life_s") = 0.0,
      py::arg("period_s") = 0.0, py::arg("alpha_rad_s2") = 0.0, py::arg("duration_s") = 0.0);

  m.def(
      "rodrigues",
      [](const py::object& axis, const py::object& angle) {
        const rsolc::Vec3 k = vec3(axis, "axis");
        auto a = array_arg<double>(angle, "angle", {-1}, "(T,)");
        auto out = empty<double>({a.shape(0), 3, 3});
        double* o = out.mutable_data();
        for (py::ssize_t i = 0; i < a.shape(0); ++i) {
          const rsolc::Mat3 r = rsolc::rodrigues(k, a.data()[i]);
          for (int row = 0; row < 3; ++row)
            for (int col = 0; col < 3; ++col) o[9 * i + 3 * row + col] = r(row, col);
        }
        return out;
      },
      py::arg("axis"), py::arg("angle"));

  m.def(
      "rotate_to_mesh_frame",
      [](const py::object& axis, const py::object& initial, const py::object& angle,
         const py::object& vectors) {
        const rsolc::Vec3 k = vec3(axis, "axis");
        auto r0 = array_arg<double>(initial, "initial", {3, 3}, "(3, 3)");
        auto a = array_arg<double>(angle, "angle", {-1}, "(T,)");
        auto v = array_arg<double>(vectors, "vectors", {a.shape(0), 3}, "(T, 3) like angle");
        rsolc::Mat3 init;
        for (int row = 0; row < 3; ++row)
          for (int col = 0; col < 3; ++col) init(row, col) = r0.data()[3 * row + col];
        auto out = empty<double>({a.shape(0), 3});
        const double *ap = a.data(), *vp = v.data();
        double* op = out.mutable_data();
        const auto n = static_cast<std::size_t>(a.shape(0));
        {
          py::gil_scoped_release release;
          rsolc::rotate_to_mesh_frame(k, init, ap, vp, n, op);
        }
        return out;
      },
      py::arg("axis"), py::arg("initial"), py::arg("angle"), py::arg("vectors"));

  m.def(
      "rotate_pairs_to_mesh_frame",
      [](const py::object& axes, const py::object& initials, const py::object& angles,
         const py::object& a, const py::object& b, int threads) {
        auto ax = array_arg<double>(axes, "axes", {-1, 3}, "(P, 3)");
        const py::ssize_t p = ax.shape(0);
        auto r0 = array_arg<double>(initials, "initials", {p, 3, 3}, "(P, 3, 3) like axes");
        auto ang = array_arg<double>(angles, "angles", {p, -1}, "(P, T) like axes");
        const py::ssize_t n = ang.shape(1);
        auto va = array_arg<double>(a, "a", {p, n, 3}, "(P, T, 3) like angles");
        auto vb = array_arg<double>(b, "b", {p, n, 3}, "(P, T, 3) like angles");
        auto out_a = empty<double>({p, n, 3});
        auto out_b = empty<double>({p, n, 3});
        const double *axp = ax.data(), *rp = r0.data(), *angp = ang.data(), *ap = va.data(),
                     *bp = vb.data();
        double *oa = out_a.mutable_data(), *ob = out_b.mutable_data();
        {
          py::gil_scoped_release release;
          rsolc::rotate_pairs_to_mesh_frame(axp, rp, angp, ap, bp, static_cast<std::size_t>(p),
                                            static_cast<std::size_t>(n), oa, ob, threads);
        }
        return py::make_tuple(out_a, out_b);
      },
      py::arg("axes"), py::arg("initials"), py::arg("angles"), py::arg("a"), py::arg("b"),
      py::arg("threads") = 0);
}

}  // namespace rsolc_py
