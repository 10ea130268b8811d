#include "bindings.hpp"

#include "rsolc/noise.hpp"

namespace rsolc_py {

void bind_noise(py::module_& m) {
  m.def(
      "standard_normal",
      [](std::uint64_t seed, std::uint64_t curve_index, py::ssize_t n) {
        require_dim(n >= 0, "n must be >= 0");
        const rsolc::CounterRng rng(seed, curve_index);
        auto out = empty<double>({n});
        for (py::ssize_t j = 0; j < n; ++j)
          out.mutable_data()[j] = rng.normal(static_cast<std::uint64_t>(j));
        return out;
      },
      py::arg("seed"), py::arg("curve_index"), py::arg("n"));

  m.def(
      "digital_counts",
      [](const py::object& mean, const py::object& variance, std::uint64_t seed,
         std::uint64_t first_curve_index, double full_well_e, int adc_bits, int threads) {
        const bool batched = ndim_of(mean, "mean") == 2;
        auto mu = batched ? array_arg<double>(mean, "mean", {-1, -1}, "(T,) or (C, T)")
                          : array_arg<double>(mean, "mean", {-1}, "(T,) or (C, T)");
        auto var = batched ? array_arg<double>(variance, "variance", {mu.shape(0), mu.shape(1)},
                                               "like mean")
                           : array_arg<double>(variance, "variance", {mu.shape(0)}, "like mean");
        const std::size_t curves = batched ? static_cast<std::size_t>(mu.shape(0)) : 1;
        const std::size_t samples = static_cast<std::size_t>(mu.shape(batched ? 1 : 0));
        std::vector<py::ssize_t> shape(mu.shape(), mu.shape() + mu.ndim());
        auto signal = empty<double>(shape);
        auto counts = empty<std::int64_t>(shape);
        const double *mp = mu.data(), *vp = var.data();
        double* sp = signal.mutable_data();
        std::int64_t* cp = counts.mutable_data();
        {
          py::gil_scoped_release release;
          rsolc::digital_counts(mp, vp, curves, samples, seed, first_curve_index, full_well_e,
                                adc_bits, sp, cp, threads);
        }
        return py::make_tuple(signal, counts);
      },
      py::arg("mean"), py::arg("variance"), py::arg("seed"), py::arg("first_curve_index"),
      py::arg("full_well_e"), py::arg("adc_bits"), py::arg("threads") = 0);
}

}  // namespace rsolc_py
