// The reservoir knobs (rc_radius, rc_leak, rc_phase) and the neurons' linear modes: the
// defaults change no number, each knob does what it says, and the modes follow from γ.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "phri/checkpoint.h"
#include "phri/reservoir.h"
#include "phri/reservoir_modes.h"
#include "phri/rope_simulator.h"
#include "phri/train_config.h"
#include "phri/trainer.h"
#include "scratch_dir.h"

namespace phri {
namespace {

// FNV-1a over every tensor's name and bytes, in file order (the metadata left out: it lists
// the config keys, which grew).
uint64_t tensor_digest(const SafetensorsFile& file) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (const SafeTensor& t : file.tensors) {
    for (const std::string* part : {&t.name, &t.bytes}) {
      for (unsigned char c : *part) {
        h ^= c;
        h *= 0x100000001b3ull;
      }
    }
  }
  return h;
}

// A job trained before the knobs existed (phri simulate --per-condition 1,1,1 --steps 40
// --seed 2; phri train --preset smoke --set epochs=2 --set n_rc=40 --seed 5) gave these
// checkpoints; the default knobs must give them bit for bit. The digests are the release
// build's rounding (-O3); the sanitizer build's -O1 rounds some sums in another order. They
// were re-pinned once, when the matrix products moved from Eigen to oneDNN (another
// summation order; the same job retrained by that binary with the knobs at their defaults).
TEST(ReservoirKnobs, DefaultsKeepEveryTrainedNumber) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "digests pinned for the release build's rounding";
#endif
  testing::ScratchDir dir("knobs");
  SimulationOptions sim;
  sim.seed = 2;
  sim.train = sim.val = sim.test = 1;
  sim.steps = 40;
  Result<Dataset> simulated = simulate_rope_dataset(sim);
  ASSERT_TRUE(simulated.ok()) << simulated.status().message();
  ASSERT_TRUE(write_dataset(*simulated, dir.file("data")).ok());
  Result<Dataset> dataset = read_dataset(dir.file("data"));
  ASSERT_TRUE(dataset.ok());
  TrainConfig config = *preset_config("smoke");
  config.epochs = 2;
  config.n_rc = 40;
  for (const auto& [flags, digest] : {std::pair{"+D+A+C", 14779227173545170166ull},
                                      std::pair{"-D-A-C", 4765943396008970423ull}}) {
    TrainHooks hooks;
    hooks.checkpoint_path = dir.file(std::string(flags) + ".safetensors");
    ASSERT_TRUE(train(*dataset, config, *parse_flags(flags), 5, hooks).ok());
    Result<SafetensorsFile> file = read_safetensors(hooks.checkpoint_path);
    ASSERT_TRUE(file.ok());
    EXPECT_EQ(tensor_digest(*file), digest) << flags;
  }
}

TEST(ReservoirKnobs, RadiusLeakAndPhaseShapeTheReservoir) {
  for (double radius : {0.5, 0.99, 1.5}) {
    Rng rng(3);
    ReservoirKnobs knobs;
    knobs.radius = radius;
    const Reservoir r = Reservoir::create(300, 2, true, rng, false, knobs);
    EXPECT_NEAR(spectral_radius(300, r.w_rc()), radius, 1e-5 * radius) << radius;
  }
  Rng a(4), b(4);
  ReservoirKnobs low;
  low.leak = 0.3;
  const Reservoir plain = Reservoir::create(200, 3, true, a);
  const Reservoir leaky = Reservoir::create(200, 3, true, b, false, low);
  EXPECT_EQ(plain.w_rc().size(), leaky.w_rc().size());  // the same draws
  for (size_t j = 0; j < leaky.gamma().size(); ++j) {
    EXPECT_LE(std::abs(leaky.gamma()[j]), 0.3f + 1e-6f);
    EXPECT_NEAR(std::abs(leaky.gamma()[j]) / std::abs(plain.gamma()[j]), 0.3, 1e-5);
  }
  for (double phase : {0.0, 0.25}) {
    Rng rng(5);
    ReservoirKnobs knobs;
    knobs.phase = phase;
    const Reservoir r = Reservoir::create(200, 3, true, rng, false, knobs);
    bool complex_weights = false;
    for (const SparseEntry& e : r.w_rc()) complex_weights |= e.value.imag() != 0.0f;
    EXPECT_TRUE(complex_weights);  // only the leak loses its phase
    for (const cfloat& g : r.gamma()) {
      const double bound = phase * std::acos(std::abs(g) / 2.0);
      EXPECT_LE(std::abs(std::arg(g)), bound + 1e-6);
      if (phase == 0.0) {
        EXPECT_EQ(g.imag(), 0.0f);
      }
    }
  }
}

TEST(ReservoirKnobs, ConfigKeysAreValidatedAndReachTheModel) {
  TrainConfig c;
  EXPECT_TRUE(apply_override(c, "rc_radius=0.5").ok());
  EXPECT_TRUE(apply_override(c, "rc_leak=0.3").ok());
  EXPECT_TRUE(apply_override(c, "rc_phase=0").ok());
  EXPECT_EQ(c.rc_radius, 0.5);
  EXPECT_EQ(c.rc_leak, 0.3);
  EXPECT_EQ(c.rc_phase, 0.0);
  for (const char* bad : {"rc_radius=0", "rc_radius=2", "rc_leak=0", "rc_leak=1.5", "rc_phase=-0.1",
                          "rc_phase=1.01", "rc_leak=nan"}) {
    TrainConfig d;
    Status s = apply_override(d, bad);
    EXPECT_FALSE(s.ok()) << bad;
    EXPECT_EQ(s.field(), std::string(bad).substr(0, std::string(bad).find('='))) << bad;
  }
  Status s = apply_json(c, nlohmann::json{{"rc_leak", 2}});
  EXPECT_EQ(s.field(), "config.rc_leak");
  const ModelShape shape = model_shape(c, 4, 2);
  EXPECT_EQ(shape.knobs.radius, 0.5);
  EXPECT_EQ(shape.knobs.leak, 0.3);
  EXPECT_EQ(shape.knobs.phase, 0.0);
  EXPECT_EQ(to_json(c)["rc_phase"], 0.0);
}

TEST(NeuronModes, FrequencyAndDecayFollowFromTheLeak) {
  // γ = 0.5: no turn, half kept; γ = 0.5 + 0.5i: 1 − γ = 0.5 − 0.5i turns by −π/4 (1/8 cycle).
  Result<Reservoir> r =
      Reservoir::from_parameters(3, 1, true, {}, {}, std::vector<cfloat>(3),
                                 {cfloat(0.5f, 0.0f), cfloat(0.5f, 0.5f), cfloat(1.0f, 0.0f)});
  ASSERT_TRUE(r.ok()) << r.status().message();
  const NeuronModes m = neuron_modes(*r);
  EXPECT_DOUBLE_EQ(m.frequency[0], 0.0);
  EXPECT_DOUBLE_EQ(m.decay[0], 0.5);
  EXPECT_NEAR(m.frequency[1], 0.125, 1e-12);
  EXPECT_NEAR(m.decay[1], std::sqrt(0.5), 1e-7);
  EXPECT_DOUBLE_EQ(m.decay[2], 0.0);  // γ = 1 forgets at once
  const Histogram h = histogram({0.0, 0.1, 0.25, 0.5, 0.7, -1.0}, 0.0, 0.5, 2);
  EXPECT_EQ(h.edges, (std::vector<double>{0.0, 0.25, 0.5}));
  EXPECT_EQ(h.counts, (std::vector<int>{2, 2}));  // 0.5 in the last bin; 0.7 and −1 left out
}

}  // namespace
}  // namespace phri
