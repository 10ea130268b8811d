#include "rsolc/nn.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <utility>

#include "rsolc/parallel.hpp"
#include "rsolc/types.hpp"

namespace rsolc::nn {

namespace {

enum class Kind {
  Input,
  Conv,
  Dense,
  Affine,  // BatchNormalization folded into scale and shift per channel
  Act,
  MaxPool,
  AvgPool,
  GlobalAvg,
  GlobalMax,
  Flatten,
  Identity
};
enum class Act { Linear, Relu, ReluGeneral, Sigmoid, Tanh, Softmax };
enum class Pad { Valid, Same, Causal };

// A per-sample tensor shape: (time, channels), or (channels,) when flat.
// -1 marks a dimension not known yet (while building without an input shape).
struct Shape {
  long time = -1;
  long channels = -1;
  bool flat = false;
};

std::string dim(long v, const char* unknown) { return v < 0 ? unknown : std::to_string(v); }

std::string shape_str(const Shape& s) {
  if (s.flat) return "(batch, " + dim(s.channels, "F") + ")";
  return "(batch, " + dim(s.time, "T") + ", " + dim(s.channels, "C") + ")";
}

std::string dims_str(const std::vector<std::size_t>& shape) {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + (shape.size() == 1 ? ",)" : ")");
}

struct Layer {
  Kind kind = Kind::Identity;
  std::string label;  // "layer 3 (Conv1D 'conv1d')"
  Act act = Act::Linear;
  long k = 1;  // kernel or pool size
  long stride = 1;
  long dilation = 1;
  long in = -1;    // Conv1D input channels, Dense input features, BN channels
  long out = -1;   // Conv1D filters, Dense units
  long axis = -1;  // BN, Softmax
  Pad pad = Pad::Valid;
  bool keepdims = false;
  double slope = 0.0, max_value = 0.0, threshold = 0.0;
  bool has_max = false;
  std::vector<double> w, b;  // kernel and bias; scale and shift for Affine

  [[noreturn]] void fail(const std::string& what) const {
    throw InvalidArgument(label + ": " + what);
  }
  void check(bool ok, const std::string& what) const {
    if (!ok) fail(what);
  }
};

Act parse_activation(const Layer& L, const std::string& name) {
  if (name == "linear" || name.empty()) return Act::Linear;
  if (name == "relu") return Act::Relu;
  if (name == "sigmoid") return Act::Sigmoid;
  if (name == "tanh") return Act::Tanh;
  if (name == "softmax") return Act::Softmax;
  L.fail("unsupported activation '" + name + "' (supported: linear, relu, sigmoid, tanh, softmax)");
}

Pad parse_padding(const Layer& L, const std::string& name, bool causal_ok) {
  if (name == "valid") return Pad::Valid;
  if (name == "same") return Pad::Same;
  if (causal_ok && name == "causal") return Pad::Causal;
  L.fail("unsupported padding '" + name + "' (supported: valid, same" +
         (causal_ok ? ", causal)" : ")"));
}

void check_channels_last(const Layer& L, const LayerSpec& s) {
  L.check(s.data_format == "channels_last",
          "data_format must be channels_last, got '" + s.data_format + "'");
}

void check_finite(const Layer& L, const Weights& w, const char* name) {
  for (double v : w.values)
    if (!std::isfinite(v)) L.fail(std::string(name) + " holds a value that is not finite");
}

void check_size(const Layer& L, const Weights& w, const char* name) {
  std::size_t n = 1;
  for (std::size_t d : w.shape) n *= d;
  L.check(n == w.values.size(), std::string(name) + " has shape " + dims_str(w.shape) + " but " +
                                    std::to_string(w.values.size()) + " values");
  check_finite(L, w, name);
}

// A 1-D weight of length n (n < 0: any, returned).
long vector_weight(const Layer& L, const Weights& w, const char* name, long n,
                   const std::string& expected) {
  L.check(w.present(), std::string(name) + " is missing; expected shape " + expected);
  check_size(L, w, name);
  L.check(w.shape.size() == 1 && (n < 0 || static_cast<long>(w.shape[0]) == n),
          std::string(name) + " must have shape " + expected + ", got " + dims_str(w.shape));
  return static_cast<long>(w.shape[0]);
}

void read_bias(Layer& L, const LayerSpec& s) {
  const std::string expected = "(" + std::to_string(L.out) + ",)";
  if (s.use_bias) {
    vector_weight(L, s.bias, "bias", L.out, expected);
    L.b = s.bias.values;
  } else {
    L.check(!s.bias.present(), "use_bias is false but a bias is given");
  }
}

Layer build_layer(const LayerSpec& s, std::size_t index) {
  Layer L;
  L.label = "layer " + std::to_string(index) + " (" + (s.type.empty() ? "?" : s.type) +
            (s.name.empty() ? "" : " '" + s.name + "'") + ")";
  const std::string& t = s.type;
  if (t == "InputLayer") {
    L.kind = Kind::Input;
    L.check(index == 0, "an InputLayer may only come first");
    L.check(
        s.input_time >= -1 && s.input_time != 0 && s.input_channels >= -1 && s.input_channels != 0,
        "the input shape (time, channels) must be positive (or -1 for any), got (" +
            std::to_string(s.input_time) + ", " + std::to_string(s.input_channels) + ")");
  } else if (t == "Conv1D" || t == "Convolution1D") {
    L.kind = Kind::Conv;
    check_channels_last(L, s);
    L.check(s.groups == 1, "only groups = 1 is supported, got " + std::to_string(s.groups));
    L.pad = parse_padding(L, s.padding, true);
    L.act = parse_activation(L, s.activation);
    L.check(s.strides >= 0, "strides must be >= 1, got " + std::to_string(s.strides));
    L.check(s.dilation_rate >= 1,
            "dilation_rate must be >= 1, got " + std::to_string(s.dilation_rate));
    L.stride = s.strides == 0 ? 1 : s.strides;
    L.dilation = s.dilation_rate;
    L.check(L.stride == 1 || L.dilation == 1,
            "strides > 1 together with dilation_rate > 1 is not supported (nor by Keras)");
    const std::string expected = "(kernel_size, input channels, filters)";
    L.check(s.kernel.present(), "kernel is missing; expected shape " + expected);
    check_size(L, s.kernel, "kernel");
    L.check(s.kernel.shape.size() == 3 && s.kernel.shape[0] > 0 && s.kernel.shape[1] > 0 &&
                s.kernel.shape[2] > 0,
            "kernel must have shape " + expected + ", got " + dims_str(s.kernel.shape));
    L.k = static_cast<long>(s.kernel.shape[0]);
    L.in = static_cast<long>(s.kernel.shape[1]);
    L.out = static_cast<long>(s.kernel.shape[2]);
    L.check(s.kernel_size == 0 || s.kernel_size == L.k,
            "kernel must have shape (" + std::to_string(s.kernel_size) + ", C_in, filters) for " +
                "kernel_size " + std::to_string(s.kernel_size) + ", got " +
                dims_str(s.kernel.shape));
    L.check(s.filters == 0 || s.filters == L.out,
            "kernel must have shape (k, C_in, " + std::to_string(s.filters) + ") for filters " +
                std::to_string(s.filters) + ", got " + dims_str(s.kernel.shape));
    L.w = s.kernel.values;
    read_bias(L, s);
  } else if (t == "Dense") {
    L.kind = Kind::Dense;
    L.act = parse_activation(L, s.activation);
    const std::string expected = "(input features, units)";
    L.check(s.kernel.present(), "kernel is missing; expected shape " + expected);
    check_size(L, s.kernel, "kernel");
    L.check(s.kernel.shape.size() == 2 && s.kernel.shape[0] > 0 && s.kernel.shape[1] > 0,
            "kernel must have shape " + expected + ", got " + dims_str(s.kernel.shape));
    L.in = static_cast<long>(s.kernel.shape[0]);
    L.out = static_cast<long>(s.kernel.shape[1]);
    L.check(s.units == 0 || s.units == L.out,
            "kernel must have shape (in, " + std::to_string(s.units) + ") for units " +
                std::to_string(s.units) + ", got " + dims_str(s.kernel.shape));
    L.w = s.kernel.values;
    read_bias(L, s);
  } else if (t == "BatchNormalization") {
    L.kind = Kind::Affine;
    L.axis = s.axis;
    L.check(s.axis == -1 || s.axis == 1 || s.axis == 2,
            "axis must be the channel (last) axis, got " + std::to_string(s.axis));
    L.check(std::isfinite(s.epsilon) && s.epsilon >= 0.0,
            "epsilon must be >= 0, got " + std::to_string(s.epsilon));
    const long c = vector_weight(L, s.moving_mean, "moving_mean", -1, "(channels,)");
    const std::string expected = "(" + std::to_string(c) + ",) like moving_mean";
    vector_weight(L, s.moving_variance, "moving_variance", c, expected);
    if (s.gamma.present()) vector_weight(L, s.gamma, "gamma", c, expected);
    if (s.beta.present()) vector_weight(L, s.beta, "beta", c, expected);
    L.in = L.out = c;
    L.w.resize(static_cast<std::size_t>(c));
    L.b.resize(static_cast<std::size_t>(c));
    for (std::size_t i = 0; i < L.w.size(); ++i) {
      const double var = s.moving_variance.values[i] + s.epsilon;
      L.check(var > 0.0,
              "moving_variance + epsilon must be > 0 (channel " + std::to_string(i) + ")");
      // As TensorFlow's batch_normalization: x * inv + (beta - mean * inv).
      const double inv = (s.gamma.present() ? s.gamma.values[i] : 1.0) / std::sqrt(var);
      L.w[i] = inv;
      L.b[i] = (s.beta.present() ? s.beta.values[i] : 0.0) - s.moving_mean.values[i] * inv;
    }
  } else if (t == "Activation") {
    L.kind = Kind::Act;
    L.act = parse_activation(L, s.activation);
  } else if (t == "ReLU" || t == "LeakyReLU") {
    L.kind = Kind::Act;
    L.check(std::isfinite(s.negative_slope) && s.negative_slope >= 0.0,
            "negative_slope must be >= 0, got " + std::to_string(s.negative_slope));
    L.check(std::isfinite(s.threshold), "threshold must be finite");
    L.has_max = !std::isnan(s.max_value);
    L.check(!L.has_max || s.max_value >= 0.0,
            "max_value must be >= 0, got " + std::to_string(s.max_value));
    L.slope = s.negative_slope;
    L.max_value = s.max_value;
    L.threshold = s.threshold;
    L.act = (L.slope == 0.0 && !L.has_max && L.threshold == 0.0) ? Act::Relu : Act::ReluGeneral;
  } else if (t == "Softmax") {
    L.kind = Kind::Act;
    L.act = Act::Softmax;
    L.axis = s.axis;
    L.check(s.axis == -1 || s.axis == 1 || s.axis == 2,
            "axis must be the last axis, got " + std::to_string(s.axis));
  } else if (t == "MaxPooling1D" || t == "MaxPool1D" || t == "AveragePooling1D" ||
             t == "AvgPool1D") {
    L.kind = (t[0] == 'M') ? Kind::MaxPool : Kind::AvgPool;
    check_channels_last(L, s);
    L.pad = parse_padding(L, s.padding, false);
    L.check(s.pool_size >= 1, "pool_size must be >= 1, got " + std::to_string(s.pool_size));
    L.check(s.strides >= 0, "strides must be >= 1, got " + std::to_string(s.strides));
    L.k = s.pool_size;
    L.stride = s.strides == 0 ? s.pool_size : s.strides;
  } else if (t == "GlobalAveragePooling1D" || t == "GlobalAvgPool1D" || t == "GlobalMaxPooling1D" ||
             t == "GlobalMaxPool1D") {
    L.kind = (t.compare(0, 9, "GlobalMax") == 0) ? Kind::GlobalMax : Kind::GlobalAvg;
    check_channels_last(L, s);
    L.keepdims = s.keepdims;
  } else if (t == "Flatten") {
    L.kind = Kind::Flatten;
    check_channels_last(L, s);
  } else if (t == "Dropout" || t == "SpatialDropout1D" || t == "GaussianDropout" ||
             t == "GaussianNoise" || t == "ActivityRegularization") {
    L.kind = Kind::Identity;
  } else {
    L.fail("unsupported layer type '" + t +
           "' (supported: InputLayer, Conv1D, Dense, BatchNormalization, Activation, ReLU, "
           "LeakyReLU, Softmax, MaxPooling1D, AveragePooling1D, GlobalAveragePooling1D, "
           "GlobalMaxPooling1D, Flatten, Dropout, SpatialDropout1D, GaussianDropout, "
           "GaussianNoise, ActivityRegularization)");
  }
  return L;
}

// Output length and left padding of a window of reach `eff` moved by
// `stride` over `time` samples (TensorFlow's rule for "same").
void window(Pad pad, long time, long eff, long stride, long& out, long& left) {
  switch (pad) {
    case Pad::Valid:
      left = 0;
      out = time >= eff ? (time - eff) / stride + 1 : 0;
      return;
    case Pad::Same: {
      out = (time + stride - 1) / stride;
      const long total = std::max<long>((out - 1) * stride + eff - time, 0);
      left = total / 2;
      return;
    }
    case Pad::Causal:
      left = eff - 1;
      out = (time - 1) / stride + 1;
      return;
  }
}

// The output shape of L for input `in`, checking the shapes that are known.
Shape infer(const Layer& L, const Shape& in) {
  Shape o = in;
  const auto need_3d = [&] {
    L.check(!in.flat, "expects a 3-D input (batch, time, channels), got " + shape_str(in));
  };
  const auto last_axis = [&] {
    const long rank = in.flat ? 2 : 3;
    L.check(L.axis == -1 || L.axis == rank - 1,
            "axis " + std::to_string(L.axis) + " is not the last axis of input " + shape_str(in));
  };
  switch (L.kind) {
    case Kind::Input:
    case Kind::Identity:
    case Kind::Act:
      if (L.kind == Kind::Act && L.act == Act::Softmax) last_axis();
      return o;
    case Kind::Conv: {
      need_3d();
      Shape want = in;
      want.channels = L.in;
      L.check(in.channels < 0 || in.channels == L.in,
              "expects input " + shape_str(want) + ", got " + shape_str(in));
      o.channels = L.out;
      if (in.time >= 0) {
        const long eff = (L.k - 1) * L.dilation + 1;
        long left = 0;
        window(L.pad, in.time, eff, L.stride, o.time, left);
        L.check(o.time >= 1, "input " + shape_str(in) + " is shorter than the kernel's reach " +
                                 std::to_string(eff) + " (kernel_size " + std::to_string(L.k) +
                                 ", dilation_rate " + std::to_string(L.dilation) + ")");
      }
      return o;
    }
    case Kind::Dense: {
      Shape want = in;
      want.channels = L.in;
      L.check(in.channels < 0 || in.channels == L.in,
              "expects input " + shape_str(want) + ", got " + shape_str(in));
      o.channels = L.out;
      return o;
    }
    case Kind::Affine: {
      last_axis();
      Shape want = in;
      want.channels = L.in;
      L.check(in.channels < 0 || in.channels == L.in,
              "expects input " + shape_str(want) + ", got " + shape_str(in));
      return o;
    }
    case Kind::MaxPool:
    case Kind::AvgPool:
      need_3d();
      if (in.time >= 0) {
        long left = 0;
        window(L.pad, in.time, L.k, L.stride, o.time, left);
        L.check(o.time >= 1,
                "input " + shape_str(in) + " is shorter than pool_size " + std::to_string(L.k));
      }
      return o;
    case Kind::GlobalAvg:
    case Kind::GlobalMax:
      need_3d();
      L.check(in.time != 0, "input " + shape_str(in) + " has no time samples");
      o.time = 1;
      o.flat = !L.keepdims;
      return o;
    case Kind::Flatten:
      if (!in.flat) {
        o.flat = true;
        o.channels = (in.time < 0 || in.channels < 0) ? -1 : in.time * in.channels;
        o.time = 1;
      }
      return o;
  }
  return o;
}

// ---- kernels over one sample ------------------------------------------------

inline double sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

// In place over `rows` rows of `cols` values (softmax per row).
void activate(const Layer& L, double* y, std::size_t rows, std::size_t cols) {
  const std::size_t n = rows * cols;
  switch (L.act) {
    case Act::Linear:
      return;
    case Act::Relu:
      for (std::size_t i = 0; i < n; ++i) y[i] = y[i] > 0.0 ? y[i] : 0.0;
      return;
    case Act::ReluGeneral:
      // Keras's relu(x, negative_slope, max_value, threshold).
      for (std::size_t i = 0; i < n; ++i) {
        const double x = y[i];
        double v = L.threshold != 0.0 ? (x > L.threshold ? x : 0.0) : (x > 0.0 ? x : 0.0);
        if (L.has_max) v = std::min(std::max(v, 0.0), L.max_value);
        if (L.slope != 0.0) v -= L.slope * std::max(L.threshold - x, 0.0);
        y[i] = v;
      }
      return;
    case Act::Sigmoid:
      for (std::size_t i = 0; i < n; ++i) y[i] = sigmoid(y[i]);
      return;
    case Act::Tanh:
      for (std::size_t i = 0; i < n; ++i) y[i] = std::tanh(y[i]);
      return;
    case Act::Softmax:
      for (std::size_t r = 0; r < rows; ++r) {
        double* v = y + r * cols;
        double m = v[0];
        for (std::size_t j = 1; j < cols; ++j) m = std::max(m, v[j]);
        double sum = 0.0;
        for (std::size_t j = 0; j < cols; ++j) {
          v[j] = std::exp(v[j] - m);
          sum += v[j];
        }
        for (std::size_t j = 0; j < cols; ++j) v[j] /= sum;
      }
      return;
  }
}

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstRows = Eigen::Map<const RowMatrix, 0, Eigen::OuterStride<>>;

// y (rows, U) = x (rows, I) W (I, U) + b, then the activation.
void matmul_bias(const Layer& L, const double* x, long rows, long I, long row_stride, double* y) {
  const long U = L.out;
  const ConstRows X(x, rows, I, Eigen::OuterStride<>(row_stride));
  const Eigen::Map<const RowMatrix> Wm(L.w.data(), I, U);
  Eigen::Map<RowMatrix> Y(y, rows, U);
  Y.noalias() = X * Wm;
  if (!L.b.empty()) Y.rowwise() += Eigen::Map<const Eigen::RowVectorXd>(L.b.data(), U);
  activate(L, y, static_cast<std::size_t>(rows), static_cast<std::size_t>(U));
}

// As a matrix product: the receptive field of output t is one row of
// (k * C) values. Without padding or dilation these rows are a strided view
// of x; otherwise they are copied into `scratch` first.
void conv1d(const Layer& L, const double* x, const Shape& in, double* y, const Shape& out,
            std::vector<double>& scratch) {
  const long T = in.time, C = in.channels, To = out.time, k = L.k, s = L.stride;
  const long eff = (k - 1) * L.dilation + 1;
  long to = 0, left = 0;
  window(L.pad, T, eff, s, to, left);
  const long right = std::max<long>((To - 1) * s + eff - T - left, 0);
  if (left == 0 && right == 0 && L.dilation == 1) {
    matmul_bias(L, x, To, k * C, s * C, y);
    return;
  }
  // Rows of the receptive fields, zero outside [0, T).
  const std::size_t n = static_cast<std::size_t>(To * k * C);
  if (scratch.size() < n) scratch.resize(n);
  double* rows = scratch.data();
  for (long t = 0; t < To; ++t)
    for (long j = 0; j < k; ++j) {
      const long ti = t * s - left + j * L.dilation;
      double* dst = rows + (t * k + j) * C;
      if (ti < 0 || ti >= T)
        std::fill(dst, dst + C, 0.0);
      else
        std::copy(x + ti * C, x + (ti + 1) * C, dst);
    }
  matmul_bias(L, rows, To, k * C, k * C, y);
}

void dense(const Layer& L, const double* x, const Shape& in, double* y) {
  const long rows = in.flat ? 1 : in.time;
  matmul_bias(L, x, rows, L.in, L.in, y);
}

void affine(const Layer& L, const double* x, const Shape& in, double* y) {
  const long rows = in.flat ? 1 : in.time, C = in.channels;
  const double *s = L.w.data(), *b = L.b.data();
  for (long r = 0; r < rows; ++r) {
    const double* xr = x + r * C;
    double* yr = y + r * C;
#pragma omp simd
    for (long c = 0; c < C; ++c) yr[c] = xr[c] * s[c] + b[c];
  }
}

void pool(const Layer& L, const double* x, const Shape& in, double* y, const Shape& out) {
  const long T = in.time, C = in.channels, To = out.time;
  long to_check = 0, left = 0;
  window(L.pad, T, L.k, L.stride, to_check, left);
  const bool is_max = L.kind == Kind::MaxPool;
  for (long t = 0; t < To; ++t) {
    const long lo = std::max<long>(t * L.stride - left, 0);
    const long hi = std::min<long>(t * L.stride - left + L.k, T);
    double* yr = y + t * C;
    const double* x0 = x + lo * C;
    for (long c = 0; c < C; ++c) yr[c] = x0[c];
    for (long ti = lo + 1; ti < hi; ++ti) {
      const double* xr = x + ti * C;
      if (is_max)
        for (long c = 0; c < C; ++c) yr[c] = std::max(yr[c], xr[c]);
      else
        for (long c = 0; c < C; ++c) yr[c] += xr[c];
    }
    if (!is_max) {
      // Padding does not count (TensorFlow's "same" average).
      const double n = static_cast<double>(hi - lo);
      for (long c = 0; c < C; ++c) yr[c] /= n;
    }
  }
}

void global_pool(const Layer& L, const double* x, const Shape& in, double* y) {
  const long T = in.time, C = in.channels;
  for (long c = 0; c < C; ++c) y[c] = x[c];
  for (long t = 1; t < T; ++t) {
    const double* xr = x + t * C;
    if (L.kind == Kind::GlobalMax)
      for (long c = 0; c < C; ++c) y[c] = std::max(y[c], xr[c]);
    else
      for (long c = 0; c < C; ++c) y[c] += xr[c];
  }
  if (L.kind == Kind::GlobalAvg)
    for (long c = 0; c < C; ++c) y[c] /= static_cast<double>(T);
}

std::size_t numel(const Shape& s) {
  return static_cast<std::size_t>(s.flat ? s.channels : s.time * s.channels);
}

}  // namespace

struct Network::Impl {
  std::vector<Layer> layers;
  long time = -1, channels = -1;

  // Shapes after every layer for a concrete input; plan[0] is the input.
  std::vector<Shape> plan(std::size_t time, std::size_t chans) const {
    require(time > 0 && chans > 0,
            "nn: the input must have time > 0 and channels > 0, got (batch, " +
                std::to_string(time) + ", " + std::to_string(chans) + ")");
    Shape s{static_cast<long>(time), static_cast<long>(chans), false};
    Shape want{this->time < 0 ? s.time : this->time,
               this->channels < 0 ? s.channels : this->channels, false};
    require(want.time == s.time && want.channels == s.channels,
            "nn: the input must have shape " + shape_str(want) + ", got " + shape_str(s));
    std::vector<Shape> shapes{s};
    for (const Layer& L : layers) shapes.push_back(infer(L, shapes.back()));
    return shapes;
  }
};

Network::Network(std::vector<LayerSpec> specs, long input_time, long input_channels)
    : impl_(std::make_unique<Impl>()) {
  require(input_time == -1 || input_time > 0,
          "nn: input_time must be > 0 or -1 (any), got " + std::to_string(input_time));
  require(input_channels == -1 || input_channels > 0,
          "nn: input_channels must be > 0 or -1 (any), got " + std::to_string(input_channels));
  require(!specs.empty(), "nn: the network has no layers");
  impl_->layers.reserve(specs.size());
  for (std::size_t i = 0; i < specs.size(); ++i) impl_->layers.push_back(build_layer(specs[i], i));
  long t = input_time, c = input_channels;
  if (impl_->layers.front().kind == Kind::Input) {
    const LayerSpec& s = specs.front();
    const auto merge = [&](long& have, long given, const char* what) {
      impl_->layers.front().check(have < 0 || given < 0 || have == given,
                                  std::string("its ") + what + " " + std::to_string(given) +
                                      " disagrees with the " + what + " " + std::to_string(have) +
                                      " asked for");
      if (have < 0) have = given;
    };
    merge(t, s.input_time, "time length");
    merge(c, s.input_channels, "channel count");
  }
  impl_->time = t;
  impl_->channels = c;
  // Check what the known input shape allows; the rest is checked per call.
  Shape s{t, c, false};
  for (const Layer& L : impl_->layers) s = infer(L, s);
  if (!s.flat)
    throw InvalidArgument(
        "nn: the network must end in a (batch, K) output, but its last layer "
        "gives " +
        shape_str(s) + "; end it with Flatten, a global pooling layer or Dense after those");
}

Network::~Network() = default;
Network::Network(Network&&) noexcept = default;
Network& Network::operator=(Network&&) noexcept = default;

std::size_t Network::num_layers() const { return impl_->layers.size(); }
long Network::input_time() const { return impl_->time; }
long Network::input_channels() const { return impl_->channels; }

std::size_t Network::output_size(std::size_t time, std::size_t channels) const {
  return numel(impl_->plan(time, channels).back());
}

void Network::forward(const double* x, std::size_t batch, std::size_t time, std::size_t channels,
                      double* out, int threads) const {
  const std::vector<Shape> shapes = impl_->plan(time, channels);
  std::size_t biggest = 0;
  for (const Shape& s : shapes) biggest = std::max(biggest, numel(s));
  const std::size_t n_in = numel(shapes.front()), n_out = numel(shapes.back());
  const std::vector<Layer>& layers = impl_->layers;
  parallel_for(batch, threads, [&](std::size_t begin, std::size_t end) {
    std::vector<double> buf_a(biggest), buf_b(biggest), scratch;
    for (std::size_t i = begin; i < end; ++i) {
      const double* cur = x + i * n_in;
      for (std::size_t l = 0; l < layers.size(); ++l) {
        const Layer& L = layers[l];
        const Shape &in = shapes[l], &o = shapes[l + 1];
        if (L.kind == Kind::Input || L.kind == Kind::Identity || L.kind == Kind::Flatten)
          continue;  // same values in the same order
        double* dst = cur == buf_a.data() ? buf_b.data() : buf_a.data();
        switch (L.kind) {
          case Kind::Conv:
            conv1d(L, cur, in, dst, o, scratch);
            break;
          case Kind::Dense:
            dense(L, cur, in, dst);
            break;
          case Kind::Affine:
            affine(L, cur, in, dst);
            break;
          case Kind::Act:
            std::memcpy(dst, cur, numel(in) * sizeof(double));
            activate(L, dst, in.flat ? 1 : static_cast<std::size_t>(in.time),
                     static_cast<std::size_t>(in.channels));
            break;
          case Kind::MaxPool:
          case Kind::AvgPool:
            pool(L, cur, in, dst, o);
            break;
          case Kind::GlobalAvg:
          case Kind::GlobalMax:
            global_pool(L, cur, in, dst);
            break;
          default:
            break;
        }
        cur = dst;
      }
      std::memcpy(out + i * n_out, cur, n_out * sizeof(double));
    }
  });
}

std::vector<double> Network::forward(const std::vector<double>& x, std::size_t batch,
                                     std::size_t time, std::size_t channels, int threads) const {
  require(x.size() == batch * time * channels,
          "nn: x must hold batch * time * channels = " + std::to_string(batch * time * channels) +
              " values, got " + std::to_string(x.size()));
  std::vector<double> out(batch * output_size(time, channels));
  forward(x.data(), batch, time, channels, out.data(), threads);
  return out;
}

}  // namespace rsolc::nn
