// Inference for the small sequential 1-D networks trained in Keras (the
// light-curve classifiers), so that classifying needs no TensorFlow at run
// time. Tensors are channels_last, as Keras stores them: the input is
// (B, T, C) row-major float64, the output (B, K). Every sample is computed
// by one thread in a fixed order, so results are bit-identical for any
// thread count.
#pragma once

#include <cstddef>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace rsolc::nn {

// A weight array: row-major values and their shape. An empty shape means
// "not given".
struct Weights {
  std::vector<double> values;
  std::vector<std::size_t> shape;
  bool present() const { return !shape.empty(); }
};

// One layer as Keras describes it. `type` is the Keras class name; the other
// fields hold its configuration (the layer reads those it needs and ignores
// the rest). Weight shapes are as Keras stores them.
//
//   InputLayer              input_time, input_channels (-1: any)
//   Conv1D                  filters, kernel_size, strides, padding (valid, same,
//                           causal), dilation_rate, use_bias, activation,
//                           kernel (k, C_in, filters), bias (filters,)
//   Dense                   units, use_bias, activation, kernel (in, units),
//                           bias (units,); on a (T, C) input it acts on C
//   BatchNormalization      axis (the last), epsilon, moving_mean,
//                           moving_variance, gamma and beta (optional)
//   Activation              activation (linear, relu, sigmoid, tanh, softmax)
//   ReLU, LeakyReLU         negative_slope, max_value, threshold
//   Softmax                 axis (the last)
//   MaxPooling1D,
//   AveragePooling1D        pool_size, strides (0: pool_size), padding
//                           (valid, same)
//   GlobalAveragePooling1D,
//   GlobalMaxPooling1D      keepdims
//   Flatten                 (T, C) -> (T * C,), row-major as Keras does
//   Dropout, SpatialDropout1D, GaussianDropout, GaussianNoise,
//   ActivityRegularization  identity at inference
//
// Layers taking data_format accept only channels_last; Conv1D only groups 1.
struct LayerSpec {
  std::string type;
  std::string name;  // for messages; may be empty

  long input_time = -1;
  long input_channels = -1;

  long filters = 0;      // Conv1D; 0: from the kernel
  long units = 0;        // Dense; 0: from the kernel
  long kernel_size = 0;  // Conv1D; 0: from the kernel
  long strides = 0;      // Conv1D (0: 1) and pooling (0: pool_size)
  long dilation_rate = 1;
  long pool_size = 0;
  long groups = 1;
  long axis = -1;
  bool keepdims = false;
  bool use_bias = true;
  double epsilon = 1e-3;
  std::string padding = "valid";
  std::string activation = "linear";
  std::string data_format = "channels_last";

  double negative_slope = 0.0;                                  // ReLU, LeakyReLU
  double max_value = std::numeric_limits<double>::quiet_NaN();  // NaN: none
  double threshold = 0.0;

  Weights kernel, bias, gamma, beta, moving_mean, moving_variance;
};

// A built network. The constructor checks every layer's configuration and
// weights, and all shapes that the input shape it knows allows (from an
// InputLayer or the arguments); errors (rsolc::InvalidArgument) name the
// layer's index, type and name and the shape it expected.
class Network {
 public:
  // input_time / input_channels: the per-sample input shape, -1 for any.
  // They must agree with a leading InputLayer.
  explicit Network(std::vector<LayerSpec> layers, long input_time = -1, long input_channels = -1);
  ~Network();
  Network(Network&&) noexcept;
  Network& operator=(Network&&) noexcept;
  Network(const Network&) = delete;
  Network& operator=(const Network&) = delete;

  // The layers after building (InputLayer and the identity layers included).
  std::size_t num_layers() const;
  long input_time() const;      // -1: any
  long input_channels() const;  // -1: any

  // K for an input of (time, channels); checks every shape on the way.
  std::size_t output_size(std::size_t time, std::size_t channels) const;

  // x: (batch, time, channels) row-major; out: (batch, K). Parallel over the
  // batch with rsolc::parallel_for; threads <= 0 uses default_threads().
  void forward(const double* x, std::size_t batch, std::size_t time, std::size_t channels,
               double* out, int threads) const;
  std::vector<double> forward(const std::vector<double>& x, std::size_t batch, std::size_t time,
                              std::size_t channels, int threads) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace rsolc::nn
