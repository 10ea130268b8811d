#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "rsolc/nn.hpp"
#include "rsolc/noise.hpp"
#include "rsolc/types.hpp"

using rsolc::nn::LayerSpec;
using rsolc::nn::Network;
using rsolc::nn::Weights;

namespace {

Weights W(std::vector<std::size_t> shape, std::vector<double> values) {
  return Weights{std::move(values), std::move(shape)};
}

LayerSpec input(long time, long channels) {
  LayerSpec s;
  s.type = "InputLayer";
  s.input_time = time;
  s.input_channels = channels;
  return s;
}

LayerSpec conv(Weights kernel, std::vector<double> bias = {}, const std::string& padding = "valid",
               long dilation = 1, long strides = 1) {
  LayerSpec s;
  s.type = "Conv1D";
  s.name = "conv";
  s.padding = padding;
  s.dilation_rate = dilation;
  s.strides = strides;
  s.use_bias = !bias.empty();
  if (s.use_bias) s.bias = W({bias.size()}, bias);
  s.kernel = std::move(kernel);
  return s;
}

LayerSpec dense(Weights kernel, std::vector<double> bias,
                const std::string& activation = "linear") {
  LayerSpec s;
  s.type = "Dense";
  s.activation = activation;
  s.bias = W({bias.size()}, bias);
  s.kernel = std::move(kernel);
  return s;
}

LayerSpec simple(const std::string& type) {
  LayerSpec s;
  s.type = type;
  return s;
}

LayerSpec activation(const std::string& name) {
  LayerSpec s = simple("Activation");
  s.activation = name;
  return s;
}

LayerSpec pooling(const std::string& type, long pool, long strides = 0,
                  const std::string& padding = "valid") {
  LayerSpec s = simple(type);
  s.pool_size = pool;
  s.strides = strides;
  s.padding = padding;
  return s;
}

// Runs one sample of shape (time, channels).
std::vector<double> run(std::vector<LayerSpec> layers, const std::vector<double>& x, long time,
                        long channels) {
  const Network net(std::move(layers));
  return net.forward(x, 1, static_cast<std::size_t>(time), static_cast<std::size_t>(channels), 1);
}

void expect_values(const std::vector<double>& got, const std::vector<double>& want,
                   double tol = 1e-12) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], want[i], tol) << "at " << i;
}

// The message of the InvalidArgument that f throws ("" if none).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const rsolc::InvalidArgument& e) {
    return e.what();
  }
  return "";
}

void expect_error(const std::string& message, std::initializer_list<const char*> parts) {
  ASSERT_FALSE(message.empty()) << "no InvalidArgument thrown";
  for (const char* p : parts)
    EXPECT_NE(message.find(p), std::string::npos) << "'" << p << "' not in: " << message;
}

const std::vector<double> ramp4{1, 2, 3, 4};
const std::vector<double> ramp5{1, 2, 3, 4, 5};

}  // namespace

TEST(NN, ConvValid) {
  // y[t] = x[t] + 10 x[t+1] + 0.5
  const auto y = run({conv(W({2, 1, 1}, {1, 10}), {0.5}), simple("Flatten")}, ramp4, 4, 1);
  expect_values(y, {21.5, 32.5, 43.5});
}

TEST(NN, ConvSameEvenKernelPadsRight) {
  // Keras "same" with k = 2: left 0, right 1.
  const auto y = run({conv(W({2, 1, 1}, {1, 10}), {}, "same"), simple("Flatten")}, ramp4, 4, 1);
  expect_values(y, {21, 32, 43, 4});
}

TEST(NN, ConvSameOddKernel) {
  // y[t] = x[t-1] + 10 x[t] + 100 x[t+1]
  const auto y =
      run({conv(W({3, 1, 1}, {1, 10, 100}), {}, "same"), simple("Flatten")}, ramp4, 4, 1);
  expect_values(y, {210, 321, 432, 43});
}

TEST(NN, ConvDilated) {
  // y[t] = x[t] + 10 x[t+2]
  const auto y = run({conv(W({2, 1, 1}, {1, 10}), {}, "valid", 2), simple("Flatten")}, ramp5, 5, 1);
  expect_values(y, {31, 42, 53});
  // same, d = 2, k = 2: reach 3, left 1: y[t] = x[t-1] + 10 x[t+1]
  const auto s = run({conv(W({2, 1, 1}, {1, 10}), {}, "same", 2), simple("Flatten")}, ramp5, 5, 1);
  expect_values(s, {20, 31, 42, 53, 4});
}

TEST(NN, ConvCausalAndStrided) {
  const auto c = run({conv(W({2, 1, 1}, {1, 10}), {}, "causal"), simple("Flatten")}, ramp4, 4, 1);
  expect_values(c, {10, 21, 32, 43});
  const auto s =
      run({conv(W({2, 1, 1}, {1, 10}), {}, "valid", 1, 2), simple("Flatten")}, ramp5, 5, 1);
  expect_values(s, {21, 43});
}

TEST(NN, ConvChannelsAndFlattenOrder) {
  // kernel[j][c][f]; f0 = x_c0, f1 = x_c1, f2 = x_c0 + x_c1. Flatten is row-major (t, f).
  const auto y =
      run({conv(W({1, 2, 3}, {1, 0, 1, 0, 1, 1})), simple("Flatten")}, {1, 2, 3, 4}, 2, 2);
  expect_values(y, {1, 2, 3, 3, 4, 7});
}

TEST(NN, ConvActivation) {
  LayerSpec c = conv(W({1, 1, 1}, {1}), {-2.5});
  c.activation = "relu";
  expect_values(run({c, simple("Flatten")}, ramp4, 4, 1), {0, 0, 0.5, 1.5});
}

TEST(NN, BatchNormalization) {
  LayerSpec bn = simple("BatchNormalization");
  bn.epsilon = 0.01;
  bn.gamma = W({2}, {2, 1});
  bn.beta = W({2}, {1, 0});
  bn.moving_mean = W({2}, {3, -1});
  bn.moving_variance = W({2}, {3.99, 0.24});
  // c0: (x - 3) / 2 * 2 + 1 = x - 2; c1: (x + 1) / 0.5 = 2x + 2
  const auto y = run({bn, simple("Flatten")}, {1, 2, 3, 4}, 2, 2);
  expect_values(y, {-1, 6, 1, 10});
  // Without gamma and beta (scale = center = False), on a flat input.
  LayerSpec plain = simple("BatchNormalization");
  plain.epsilon = 0.0;
  plain.moving_mean = W({2}, {1, 2});
  plain.moving_variance = W({2}, {4, 16});
  expect_values(run({simple("Flatten"), plain}, {5, 10}, 1, 2), {2, 2});
}

TEST(NN, Pooling) {
  const std::vector<double> x{1, 5, 3, 2, 4};
  expect_values(run({pooling("MaxPooling1D", 2), simple("Flatten")}, x, 5, 1), {5, 3});
  expect_values(run({pooling("MaxPooling1D", 2, 1), simple("Flatten")}, x, 5, 1), {5, 5, 3, 4});
  expect_values(run({pooling("AveragePooling1D", 2), simple("Flatten")}, x, 5, 1), {3, 2.5});
  expect_values(run({pooling("AveragePooling1D", 3, 1), simple("Flatten")}, x, 5, 1),
                {3, 10.0 / 3, 3});
  // "same", p = s = 2 over 5: windows {0, 1}, {2, 3}, {4}; padding is not averaged.
  expect_values(run({pooling("MaxPooling1D", 2, 2, "same"), simple("Flatten")}, x, 5, 1),
                {5, 3, 4});
  expect_values(run({pooling("AveragePooling1D", 2, 2, "same"), simple("Flatten")}, x, 5, 1),
                {3, 2.5, 4});
  // Two channels are pooled separately.
  expect_values(run({pooling("MaxPooling1D", 2), simple("Flatten")}, {1, 8, 3, 2}, 2, 2), {3, 8});
}

TEST(NN, GlobalPooling) {
  const std::vector<double> x{1, -1, 4, -5, 7, -3};  // (3, 2)
  expect_values(run({simple("GlobalAveragePooling1D")}, x, 3, 2), {4, -3});
  expect_values(run({simple("GlobalMaxPooling1D")}, x, 3, 2), {7, -1});
  LayerSpec keep = simple("GlobalMaxPooling1D");
  keep.keepdims = true;
  expect_values(run({keep, simple("Flatten")}, x, 3, 2), {7, -1});
}

TEST(NN, DenseFlatAndPerTimeStep) {
  // y = x W + b with W (2, 3)
  const auto d = dense(W({2, 3}, {1, 2, 3, 4, 5, 6}), {0.5, 0, -1});
  expect_values(run({simple("Flatten"), d}, {1, 2}, 2, 1), {9.5, 12, 14});
  // On (T, C) Dense acts on C for every time step.
  expect_values(run({d, simple("Flatten")}, {1, 2, 0, 1}, 2, 2), {9.5, 12, 14, 4.5, 5, 5});
  // relu and the identity layers
  const auto r = dense(W({2, 1}, {1, -1}), {0}, "relu");
  expect_values(run({simple("Flatten"), simple("Dropout"), r, simple("ActivityRegularization")},
                    {1, 3}, 2, 1),
                {0});
}

TEST(NN, SoftmaxIsStableAndSumsToOne) {
  const auto p = run({simple("Flatten"), activation("softmax")}, {1000, 1001, 999}, 3, 1);
  const double e1 = std::exp(-1.0), e2 = std::exp(-2.0), z = 1 + e1 + e2;
  expect_values(p, {e1 / z, 1 / z, e2 / z}, 1e-15);
  double sum = 0;
  for (double v : p) sum += v;
  EXPECT_NEAR(sum, 1.0, 1e-15);
  // Per time step on (T, C), and the Softmax layer and Dense's activation.
  const auto q = run({simple("Softmax"), simple("Flatten")}, {0, 0, 5, 5}, 2, 2);
  expect_values(q, {0.5, 0.5, 0.5, 0.5});
  const auto d = dense(W({1, 2}, {1, -1}), {0, 0}, "softmax");
  const auto r = run({simple("Flatten"), d}, {-800}, 1, 1);
  EXPECT_NEAR(r[0], 0.0, 1e-300);
  EXPECT_NEAR(r[1], 1.0, 1e-15);
}

TEST(NN, Activations) {
  const std::vector<double> x{-2, -0.5, 0.5, 8};
  const auto f = simple("Flatten");
  expect_values(run({f, activation("relu")}, x, 4, 1), {0, 0, 0.5, 8});
  expect_values(run({f, activation("linear")}, x, 4, 1), x);
  expect_values(run({f, activation("tanh")}, x, 4, 1),
                {std::tanh(-2.0), std::tanh(-0.5), std::tanh(0.5), std::tanh(8.0)});
  expect_values(run({f, activation("sigmoid")}, x, 4, 1),
                {1 / (1 + std::exp(2.0)), 1 / (1 + std::exp(0.5)), 1 / (1 + std::exp(-0.5)),
                 1 / (1 + std::exp(-8.0))});
  expect_values(run({f, simple("ReLU")}, x, 4, 1), {0, 0, 0.5, 8});
  LayerSpec leaky = simple("LeakyReLU");
  leaky.negative_slope = 0.1;
  leaky.max_value = 6;
  expect_values(run({f, leaky}, x, 4, 1), {-0.2, -0.05, 0.5, 6});
}

TEST(NN, IdenticalForOneAndManyThreads) {
  // Conv -> ReLU -> BN -> MaxPool -> Conv (same) -> Flatten -> Dense -> softmax, random weights.
  const rsolc::CounterRng rng(11, 0);
  std::uint64_t counter = 0;
  const auto random = [&](std::vector<std::size_t> shape) {
    std::size_t n = 1;
    for (auto d : shape) n *= d;
    std::vector<double> v(n);
    for (auto& e : v) e = rng.normal(counter++);
    return W(shape, v);
  };
  LayerSpec bn = simple("BatchNormalization");
  bn.gamma = random({4});
  bn.beta = random({4});
  bn.moving_mean = random({4});
  bn.moving_variance = W({4}, {0.5, 1, 2, 3});
  LayerSpec c1 = conv(random({5, 2, 4}), random({4}).values);
  c1.activation = "relu";
  std::vector<LayerSpec> layers{input(40, 2),
                                c1,
                                bn,
                                pooling("MaxPooling1D", 3),
                                conv(random({4, 4, 3}), random({3}).values, "same"),
                                simple("Flatten"),
                                dense(random({36, 5}), random({5}).values, "softmax")};
  const Network net(layers);
  EXPECT_EQ(net.output_size(40, 2), 5u);
  const std::size_t batch = 37;
  std::vector<double> x(batch * 40 * 2);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = rng.normal(1000 + i);
  const auto one = net.forward(x, batch, 40, 2, 1);
  ASSERT_EQ(one.size(), batch * 5);
  for (int threads : {2, 3, 8, 0}) {
    const auto many = net.forward(x, batch, 40, 2, threads);
    ASSERT_EQ(many.size(), one.size());
    EXPECT_EQ(std::memcmp(one.data(), many.data(), one.size() * sizeof(double)), 0)
        << threads << " threads";
  }
  // Each sample alone gives the same row as in the batch.
  const std::vector<double> x7(x.begin() + 7 * 80, x.begin() + 8 * 80);
  const auto row = net.forward(x7, 1, 40, 2, 1);
  EXPECT_EQ(std::memcmp(row.data(), one.data() + 7 * 5, 5 * sizeof(double)), 0);
  double sum = 0;
  for (std::size_t k = 0; k < 5; ++k) sum += one[k];
  EXPECT_NEAR(sum, 1.0, 1e-14);
}

TEST(NN, ShapeErrorsNameTheLayerAndTheExpectedShape) {
  const auto k3 = W({2, 3, 1}, {1, 1, 1, 1, 1, 1});
  // The kernel wants 3 channels, the input has 1.
  expect_error(error_of([&] { Network({input(10, 1), conv(k3), simple("Flatten")}); }),
               {"layer 1", "Conv1D", "(batch, 10, 3)", "(batch, 10, 1)"});
  // Dense after Flatten: 9 features from (9, 1) but the kernel wants 4.
  expect_error(error_of([&] {
                 Network({input(9, 1), simple("Flatten"), dense(W({4, 1}, {1, 1, 1, 1}), {0})});
               }),
               {"layer 2", "Dense", "(batch, 4)", "(batch, 9)"});
  // Without an input shape the same is found when called.
  const Network late({simple("Flatten"), dense(W({4, 1}, {1, 1, 1, 1}), {0})});
  expect_error(error_of([&] { late.output_size(9, 1); }), {"layer 1", "(batch, 4)", "(batch, 9)"});
  EXPECT_EQ(late.output_size(2, 2), 1u);
  // The input disagrees with the InputLayer.
  const Network fixed({input(4, 1), simple("Flatten")});
  expect_error(error_of([&] { fixed.forward(std::vector<double>(5), 1, 5, 1, 1); }),
               {"(batch, 4, 1)", "(batch, 5, 1)"});
  // Too short for the kernel or the pool.
  expect_error(
      error_of([&] { Network({input(1, 1), conv(W({2, 1, 1}, {1, 1})), simple("Flatten")}); }),
      {"layer 1", "shorter"});
  expect_error(
      error_of([&] { Network({input(3, 1), pooling("MaxPooling1D", 4), simple("Flatten")}); }),
      {"layer 1", "MaxPooling1D", "pool_size 4"});
  // Bad weights and configurations.
  expect_error(error_of([&] { Network({conv(W({2, 1}, {1, 1})), simple("Flatten")}); }),
               {"layer 0", "kernel must have shape (kernel_size, input channels, filters)"});
  LayerSpec no_bias = conv(W({2, 1, 2}, {1, 1, 1, 1}), {0, 0});
  no_bias.bias = W({3}, {0, 0, 0});
  expect_error(error_of([&] { Network({no_bias, simple("Flatten")}); }),
               {"layer 0", "bias must have shape (2,)"});
  LayerSpec wrong_size = conv(W({2, 1, 1}, {1}));
  expect_error(error_of([&] { Network({wrong_size, simple("Flatten")}); }), {"1 values"});
  LayerSpec nan_kernel = conv(W({1, 1, 1}, {std::nan("")}));
  expect_error(error_of([&] { Network({nan_kernel, simple("Flatten")}); }), {"not finite"});
  LayerSpec bn = simple("BatchNormalization");
  bn.moving_mean = W({2}, {0, 0});
  expect_error(error_of([&] { Network({bn, simple("Flatten")}); }),
               {"layer 0", "moving_variance is missing", "(2,)"});
  bn.moving_variance = W({2}, {1, 1});
  bn.axis = 1;
  expect_error(error_of([&] { Network({input(5, 2), bn, simple("Flatten")}); }),
               {"layer 1", "axis 1"});
  LayerSpec groups = conv(W({1, 1, 1}, {1}));
  groups.groups = 2;
  expect_error(error_of([&] { Network({groups, simple("Flatten")}); }), {"groups"});
  LayerSpec fmt = simple("Flatten");
  fmt.data_format = "channels_first";
  expect_error(error_of([&] { Network({fmt}); }), {"channels_last"});
  expect_error(error_of([&] { Network({simple("LSTM")}); }), {"layer 0", "unsupported", "LSTM"});
  expect_error(error_of([&] { Network({activation("gelu"), simple("Flatten")}); }),
               {"unsupported activation 'gelu'"});
  expect_error(error_of([&] { Network({simple("Flatten"), input(3, 1)}); }),
               {"layer 1", "InputLayer may only come first"});
  // The output must be (batch, K).
  expect_error(error_of([&] { Network({conv(W({1, 1, 1}, {1}))}); }), {"(batch, K)"});
  expect_error(error_of([&] { Network({simple("GlobalMaxPooling1D"), conv(W({1, 1, 1}, {1}))}); }),
               {"layer 1", "3-D input"});
  expect_error(error_of([&] { Network(std::vector<LayerSpec>{}); }), {"no layers"});
  expect_error(error_of([&] { Network({simple("Flatten")}, 0, 1); }), {"input_time"});
  expect_error(error_of([&] { Network({input(4, 1), simple("Flatten")}, 5, 1); }), {"disagrees"});
}
