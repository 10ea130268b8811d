#include "bindings.hpp"

#include "rsolc/radiometry.hpp"

namespace rsolc_py {

namespace {
template <class F>
py::array_t<double> map_array(const py::object& a, const char* name, F&& f) {
  auto in = array_arg<double>(a, name, {-1}, "(N,)");
  auto out = empty<double>({in.shape(0)});
  for (py::ssize_t i = 0; i < in.shape(0); ++i) out.mutable_data()[i] = f(in.data()[i]);
  return out;
}
}  // namespace

void bind_radiometry(py::module_& m) {
  py::class_<rsolc::Telescope>(m, "Telescope")
      .def(py::init<>())
      .def_readwrite("aperture_m", &rsolc::Telescope::aperture_m)
      .def_readwrite("focal_length_m", &rsolc::Telescope::focal_length_m)
      .def_readwrite("pixel_pitch_m", &rsolc::Telescope::pixel_pitch_m)
      .def_readwrite("quantum_efficiency", &rsolc::Telescope::quantum_efficiency)
      .def_readwrite("optical_transmittance", &rsolc::Telescope::optical_transmittance)
      .def_readwrite("lambda_lo_m", &rsolc::Telescope::lambda_lo_m)
      .def_readwrite("lambda_hi_m", &rsolc::Telescope::lambda_hi_m)
      .def_readwrite("integration_time_s", &rsolc::Telescope::integration_time_s)
      .def_readwrite("dark_current_e_s", &rsolc::Telescope::dark_current_e_s)
      .def_readwrite("read_noise_e", &rsolc::Telescope::read_noise_e)
      .def_readwrite("binning", &rsolc::Telescope::binning)
      .def_readwrite("full_well_e", &rsolc::Telescope::full_well_e)
      .def_readwrite("adc_bits", &rsolc::Telescope::adc_bits)
      .def_readwrite("transect_width_px", &rsolc::Telescope::transect_width_px)
      .def("validate", &rsolc::Telescope::validate);

  py::class_<rsolc::Atmosphere>(m, "Atmosphere")
      .def(py::init<>())
      .def_readwrite("r0_zenith_m", &rsolc::Atmosphere::r0_zenith_m)
      .def_readwrite("sky_brightness_mag_arcsec2", &rsolc::Atmosphere::sky_brightness_mag_arcsec2)
      .def_readwrite("zenith_transmittance", &rsolc::Atmosphere::zenith_transmittance)
      .def_readwrite("t_sun_k", &rsolc::Atmosphere::t_sun_k)
      .def("validate", &rsolc::Atmosphere::validate);

  m.def("band_solar_irradiance", &rsolc::band_solar_irradiance, py::arg("lambda_lo_m"),
        py::arg("lambda_hi_m"), py::arg("t_sun_k") = rsolc::constants::t_sun_k);
  m.def(
      "air_mass", [](const py::object& z) { return map_array(z, "zenith_rad", rsolc::air_mass); },
      py::arg("zenith_rad"));
  m.def(
      "atmospheric_transmittance",
      [](const py::object& z, double tau) {
        return map_array(z, "zenith_rad",
                         [tau](double v) { return rsolc::atmospheric_transmittance(v, tau); });
      },
      py::arg("zenith_rad"), py::arg("tau_zenith"));
  m.def(
      "fried_parameter",
      [](double r0, const py::object& z) {
        return map_array(z, "zenith_rad", [r0](double v) { return rsolc::fried_parameter(r0, v); });
      },
      py::arg("r0_zenith_m"), py::arg("zenith_rad"));
  m.def("structure_constant", &rsolc::structure_constant, py::arg("r0_zenith_m"));
  m.def("ifov_rad", &rsolc::ifov_rad, py::arg("pixel_pitch_m"), py::arg("focal_length_m"));
  m.def("sky_electron_rate", &rsolc::sky_electron_rate, py::arg("telescope"),
        py::arg("atmosphere"));

  m.def(
      "expected_signal",
      [](const py::object& intensity, const py::object& range_m, const py::object& zenith_rad,
         const py::object& angular_rate_rad_s, const py::object& projected_area_m2,
         const py::object& illumination, const rsolc::Telescope& tel, const rsolc::Atmosphere& atm,
         int threads) {
        auto in = array_arg<double>(intensity, "intensity", {-1}, "(N,)");
        const py::ssize_t n = in.shape(0);
        auto r = array_arg<double>(range_m, "range_m", {n}, "(N,) like intensity");
        auto z = array_arg<double>(zenith_rad, "zenith_rad", {n}, "(N,) like intensity");
        auto w =
            array_arg<double>(angular_rate_rad_s, "angular_rate_rad_s", {n}, "(N,) like intensity");
        auto a =
            array_arg<double>(projected_area_m2, "projected_area_m2", {n}, "(N,) like intensity");
        auto il = array_arg<double>(illumination, "illumination", {n}, "(N,) like intensity");
        const char* names[] = {"q_so",     "q_sky", "m0",       "m",  "m_dl",
                               "fraction", "mean",  "variance", "snr"};
        std::vector<py::array_t<double>> outs;
        for (int i = 0; i < 9; ++i) outs.push_back(empty<double>({n}));
        rsolc::SignalInputs sin{in.data(),
                                r.data(),
                                z.data(),
                                w.data(),
                                a.data(),
                                il.data(),
                                static_cast<std::size_t>(n)};
        rsolc::SignalOutputs sout{
            outs[0].mutable_data(), outs[1].mutable_data(), outs[2].mutable_data(),
            outs[3].mutable_data(), outs[4].mutable_data(), outs[5].mutable_data(),
            outs[6].mutable_data(), outs[7].mutable_data(), outs[8].mutable_data()};
        {
          py::gil_scoped_release release;
          rsolc::expected_signal(sin, tel, atm, sout, threads);
        }
        py::dict d;
        for (int i = 0; i < 9; ++i) d[names[i]] = outs[i];
        return d;
      },
      py::arg("intensity"), py::arg("range_m"), py::arg("zenith_rad"),
      py::arg("angular_rate_rad_s"), py::arg("projected_area_m2"), py::arg("illumination"),
      py::arg("telescope"), py::arg("atmosphere"), py::arg("threads") = 0);
}

}  // namespace rsolc_py
