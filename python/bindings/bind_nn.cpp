#include "bindings.hpp"

#include <cmath>
#include <limits>

#include "rsolc/nn.hpp"

namespace rsolc_py {

namespace {

// Reads one layer dict; `where` ("layers[3]") prefixes every message.
class LayerDict {
 public:
  LayerDict(const py::dict& d, std::string where) : d_(d), where_(std::move(where)) {}

  bool has(const char* key) const { return d_.contains(key) && !d_[key].is_none(); }

  std::string label(const char* key) const { return where_ + "['" + key + "']"; }

  // An int, or a 1-element list/tuple of one (Keras writes kernel_size=(5,)).
  long get_int(const char* key, long fallback) const {
    if (!has(key)) return fallback;
    py::object v = d_[key];
    if (py::isinstance<py::tuple>(v) || py::isinstance<py::list>(v)) {
      auto seq = py::reinterpret_borrow<py::sequence>(v);
      if (seq.size() != 1)
        throw py::value_error(label(key) + " must be an int or hold one, got " +
                              py::repr(v).cast<std::string>());
      v = seq[0];
    }
    if (py::isinstance<py::bool_>(v) || !py::hasattr(v, "__index__"))
      throw py::type_error(label(key) + " must be an int, got " + py::repr(v).cast<std::string>());
    return v.attr("__index__")().cast<long>();
  }

  double get_float(const char* key, double fallback) const {
    if (!has(key)) return fallback;
    py::object v = d_[key];
    if (py::isinstance<py::bool_>(v) || !py::hasattr(v, "__float__"))
      throw py::type_error(label(key) + " must be a number, got " +
                           py::repr(v).cast<std::string>());
    return v.attr("__float__")().cast<double>();
  }

  bool get_bool(const char* key, bool fallback) const {
    if (!has(key)) return fallback;
    py::object v = d_[key];
    const std::string type = py::str(py::type::of(v).attr("__name__")).cast<std::string>();
    if (!py::isinstance<py::bool_>(v) && type != "bool_" && type != "bool")
      throw py::type_error(label(key) + " must be a bool, got " + py::repr(v).cast<std::string>());
    return py::bool_(v).cast<bool>();
  }

  std::string get_str(const char* key, const std::string& fallback) const {
    if (!has(key)) return fallback;
    py::object v = d_[key];
    if (!py::isinstance<py::str>(v))
      throw py::type_error(label(key) + " must be a str, got " + py::repr(v).cast<std::string>());
    return v.cast<std::string>();
  }

  rsolc::nn::Weights get_array(const char* key) const {
    rsolc::nn::Weights w;
    if (!has(key)) return w;
    const std::string name = label(key);
    const py::object v = d_[key];
    const py::ssize_t nd = ndim_of(v, name.c_str());
    py::array_t<double, py::array::c_style> a;
    if (nd == 1)
      a = array_arg<double>(v, name.c_str(), {-1}, "(n,)");
    else if (nd == 2)
      a = array_arg<double>(v, name.c_str(), {-1, -1}, "(n, m)");
    else if (nd == 3)
      a = array_arg<double>(v, name.c_str(), {-1, -1, -1}, "(k, n, m)");
    else
      throw py::value_error(name + " must be a 1-, 2- or 3-D array, got shape " +
                            shape_string(py::reinterpret_borrow<py::array>(v)));
    w.values.assign(a.data(), a.data() + a.size());
    for (py::ssize_t i = 0; i < a.ndim(); ++i)
      w.shape.push_back(static_cast<std::size_t>(a.shape(i)));
    return w;
  }

  // InputLayer's batch_shape (Keras 3) or batch_input_shape (Keras 2):
  // (None, time, channels), None for any.
  void get_input_shape(rsolc::nn::LayerSpec& s) const {
    const char* key = has("batch_shape") ? "batch_shape" : "batch_input_shape";
    if (!has(key)) return;
    const py::object v = d_[key];
    if (!(py::isinstance<py::tuple>(v) || py::isinstance<py::list>(v)) || py::len(v) != 3)
      throw py::value_error(label(key) + " must be (None, time, channels), got " +
                            py::repr(v).cast<std::string>());
    auto seq = py::reinterpret_borrow<py::sequence>(v);
    long dims[2] = {-1, -1};
    for (int i = 0; i < 2; ++i) {
      const py::object e = seq[static_cast<std::size_t>(i + 1)];
      if (e.is_none()) continue;
      if (py::isinstance<py::bool_>(e) || !py::hasattr(e, "__index__"))
        throw py::type_error(label(key) + " must hold ints or None, got " +
                             py::repr(v).cast<std::string>());
      dims[i] = e.attr("__index__")().cast<long>();
    }
    s.input_time = dims[0];
    s.input_channels = dims[1];
  }

 private:
  const py::dict& d_;
  std::string where_;
};

rsolc::nn::LayerSpec layer_spec(const py::handle& item, std::size_t index) {
  const std::string where = "layers[" + std::to_string(index) + "]";
  if (!py::isinstance<py::dict>(item)) throw py::type_error(where + " must be a dict");
  const auto d = py::reinterpret_borrow<py::dict>(item);
  const LayerDict r(d, where);
  if (!r.has("type")) throw py::value_error(where + " has no 'type' (the Keras class name)");
  rsolc::nn::LayerSpec s;
  s.type = r.get_str("type", "");
  s.name = r.get_str("name", "");
  r.get_input_shape(s);
  s.filters = r.get_int("filters", s.filters);
  s.units = r.get_int("units", s.units);
  s.kernel_size = r.get_int("kernel_size", s.kernel_size);
  s.strides = r.get_int("strides", s.strides);
  s.dilation_rate = r.get_int("dilation_rate", s.dilation_rate);
  s.pool_size = r.get_int("pool_size", s.pool_size);
  s.groups = r.get_int("groups", s.groups);
  s.axis = r.get_int("axis", s.axis);
  s.keepdims = r.get_bool("keepdims", s.keepdims);
  s.use_bias = r.get_bool("use_bias", s.use_bias);
  s.epsilon = r.get_float("epsilon", s.epsilon);
  s.padding = r.get_str("padding", s.padding);
  s.activation = r.get_str("activation", s.activation);
  s.data_format = r.get_str("data_format", s.data_format);
  // LeakyReLU: negative_slope (Keras 3) or alpha (Keras 2), 0.3 by default.
  const double slope = s.type == "LeakyReLU" ? r.get_float("alpha", 0.3) : 0.0;
  s.negative_slope = r.get_float("negative_slope", slope);
  s.max_value = r.get_float("max_value", std::numeric_limits<double>::quiet_NaN());
  s.threshold = r.get_float("threshold", 0.0);
  s.kernel = r.get_array("kernel");
  s.bias = r.get_array("bias");
  s.gamma = r.get_array("gamma");
  s.beta = r.get_array("beta");
  s.moving_mean = r.get_array("moving_mean");
  s.moving_variance = r.get_array("moving_variance");
  return s;
}

std::vector<rsolc::nn::LayerSpec> layer_specs(const py::object& layers) {
  if (!py::isinstance<py::list>(layers) && !py::isinstance<py::tuple>(layers))
    throw py::type_error("layers must be a list of dicts");
  std::vector<rsolc::nn::LayerSpec> specs;
  std::size_t i = 0;
  for (const py::handle item : layers) specs.push_back(layer_spec(item, i++));
  return specs;
}

py::array_t<double> forward(const rsolc::nn::Network& net, const py::object& x, int threads) {
  auto a = array_arg<double>(x, "x", {-1, -1, -1}, "(B, T, C)");
  const auto batch = static_cast<std::size_t>(a.shape(0));
  const auto time = static_cast<std::size_t>(a.shape(1));
  const auto channels = static_cast<std::size_t>(a.shape(2));
  const std::size_t k = net.output_size(time, channels);
  auto out = empty<double>({a.shape(0), static_cast<py::ssize_t>(k)});
  const double* xp = a.data();
  double* op = out.mutable_data();
  {
    py::gil_scoped_release release;
    net.forward(xp, batch, time, channels, op, threads);
  }
  return out;
}

py::object dim_or_none(long v) { return v < 0 ? py::object(py::none()) : py::object(py::int_(v)); }

}  // namespace

void bind_nn(py::module_& m) {
  py::class_<rsolc::nn::Network>(m, "NNModel",
                                 "A sequential 1-D network (Keras layer dicts), built once.")
      .def(py::init([](const py::object& layers, const py::object& input_shape) {
             long time = -1, channels = -1;
             if (!input_shape.is_none()) {
               if (!(py::isinstance<py::tuple>(input_shape) ||
                     py::isinstance<py::list>(input_shape)) ||
                   py::len(input_shape) != 2)
                 throw py::type_error("input_shape must be (time, channels), None for any");
               const auto shape = py::reinterpret_borrow<py::sequence>(input_shape);
               const py::object t = shape[0], c = shape[1];
               time = t.is_none() ? -1 : t.cast<long>();
               channels = c.is_none() ? -1 : c.cast<long>();
             }
             return rsolc::nn::Network(layer_specs(layers), time, channels);
           }),
           py::arg("layers"), py::arg("input_shape") = py::none())
      .def("forward", &forward, py::arg("x"), py::arg("threads") = 0)
      .def("output_size", &rsolc::nn::Network::output_size, py::arg("time"), py::arg("channels"))
      .def_property_readonly("num_layers", &rsolc::nn::Network::num_layers)
      .def_property_readonly("input_shape", [](const rsolc::nn::Network& n) {
        return py::make_tuple(dim_or_none(n.input_time()), dim_or_none(n.input_channels()));
      });

  m.def(
      "nn_forward",
      [](const py::object& layers, const py::object& x, int threads) {
        auto a = array_arg<double>(x, "x", {-1, -1, -1}, "(B, T, C)");
        const rsolc::nn::Network net(layer_specs(layers), static_cast<long>(a.shape(1)),
                                     static_cast<long>(a.shape(2)));
        return forward(net, a, threads);
      },
      py::arg("layers"), py::arg("x"), py::arg("threads") = 0);
}

}  // namespace rsolc_py
