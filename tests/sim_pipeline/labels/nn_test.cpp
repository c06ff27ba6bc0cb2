// The networks reproduce the self-test values that PyTorch computed from the original TorchScript
// files (POLICY.md), and Run / Step do not allocate.
#include <gtest/gtest.h>

#include <vector>

#include "alloc_counter.hpp"
#include "voxtrav/sim/labels/nn.hpp"
#include "voxtrav/sim/terrain/terrain.hpp"

namespace vl = voxtrav::sim::labels;

namespace {
std::string PolicyDir() { return vl::DefaultAssetDir() + "/policies/anymal_c_flat"; }
}  // namespace

TEST(sim_pipeline_labels_nn, PolicySelfTest) {
  vl::Mlp mlp;
  const voxtrav::Status st = vl::Mlp::LoadJson(PolicyDir() + "/policy_mlp.json", &mlp);
  ASSERT_TRUE(st.ok()) << st.message();
  ASSERT_EQ(mlp.input_size(), 48);
  ASSERT_EQ(mlp.output_size(), 12);
  std::vector<float> in(48), out(12);
  for (int i = 0; i < 48; ++i) in[static_cast<std::size_t>(i)] = -1.0f + 2.0f * static_cast<float>(i) / 47.0f;
  auto ws = mlp.MakeWorkspace();
  mlp.Run(in.data(), out.data(), &ws);
  const float expected[4] = {-1.76425f, -0.156781f, 1.09922f, -0.376438f};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(out[static_cast<std::size_t>(i)], expected[i], 2e-5f) << i;
}

TEST(sim_pipeline_labels_nn, ActuatorSelfTest) {
  vl::LstmNet net;
  const voxtrav::Status st = vl::LstmNet::LoadJson(PolicyDir() + "/actuator_lstm.json", &net);
  ASSERT_TRUE(st.ok()) << st.message();
  auto state = net.MakeState();
  const float in[2] = {0.1f, -0.5f};
  float out1 = 0.0f, out2 = 0.0f;
  net.Step(in, &out1, &state);
  net.Step(in, &out2, &state);
  EXPECT_NEAR(out1, 6.62002f, 1e-4f);
  EXPECT_NEAR(out2, 10.4242f, 1e-4f);
  state.Reset();
  float again = 0.0f;
  net.Step(in, &again, &state);
  EXPECT_FLOAT_EQ(again, out1);
}

TEST(sim_pipeline_labels_nn, RunDoesNotAllocate) {
  vl::Mlp mlp;
  ASSERT_TRUE(vl::Mlp::LoadJson(PolicyDir() + "/policy_mlp.json", &mlp).ok());
  vl::LstmNet net;
  ASSERT_TRUE(vl::LstmNet::LoadJson(PolicyDir() + "/actuator_lstm.json", &net).ok());
  std::vector<float> in(48, 0.1f), out(12);
  auto ws = mlp.MakeWorkspace();
  auto state = net.MakeState();
  const float a[2] = {0.1f, 0.2f};
  float t = 0.0f;
  voxtrav::test::AllocScope scope;
  mlp.Run(in.data(), out.data(), &ws);
  net.Step(a, &t, &state);
  EXPECT_EQ(scope.allocations(), 0u);
}

TEST(sim_pipeline_labels_nn, RejectsMissingAndMalformedFiles) {
  vl::Mlp mlp;
  EXPECT_EQ(vl::Mlp::LoadJson("/nonexistent.json", &mlp).code(), voxtrav::StatusCode::kNotFound);
  vl::LstmNet net;
  EXPECT_EQ(vl::LstmNet::LoadJson(PolicyDir() + "/policy_mlp.json", &net).code(), voxtrav::StatusCode::kCorrupt);
  EXPECT_EQ(vl::Mlp::LoadJson(PolicyDir() + "/actuator_lstm.json", &mlp).code(), voxtrav::StatusCode::kCorrupt);
}
