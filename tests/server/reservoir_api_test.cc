// The reservoir analysis routes with knobs: natural frequencies and decays against a hand
// computation from the drawn leaks, refusals naming the knob, and a dataset's wrist frequencies.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>

#include "phri/reservoir.h"
#include "phri/rng.h"
#include "server_harness.h"

namespace phri::testing {
namespace {

class ReservoirApi : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<ServerProcess>(dir_.path() / "data",
                                              std::vector<std::string>{"--jobs", "1"});
    ASSERT_TRUE(server_->start()) << server_->log();
  }
  ScratchDir dir_{"reservoir-api"};
  std::unique_ptr<ServerProcess> server_;
};

TEST_F(ReservoirApi, FrequenciesFollowFromTheLeaksOfTheDrawnReservoir) {
  Reply r = server_->get(
      "/api/v1/reservoir/frequencies?kind=crc&n=40&inputs=2&seed=7&rc_leak=0.5&rc_phase=0.25&"
      "dt=0.05&bins=8");
  ASSERT_EQ(r.status, 200) << r.body;
  const json j = r.parsed();
  ReservoirKnobs knobs;
  knobs.leak = 0.5;
  knobs.phase = 0.25;
  Rng rng(7);
  const Reservoir reservoir = Reservoir::create(40, 2, true, rng, false, knobs);
  ASSERT_EQ(j["neurons"]["frequency_hz"].size(), 40u);
  int counted = 0;
  for (int k = 0; k < 40; ++k) {
    const std::complex<double> g(reservoir.gamma()[k].real(), reservoir.gamma()[k].imag());
    const double hz = std::abs(std::arg(1.0 - g)) / (2 * M_PI) / 0.05;
    EXPECT_NEAR(j["neurons"]["frequency_hz"][k].get<double>(), hz, 1e-12) << k;
    EXPECT_NEAR(j["neurons"]["decay"][k].get<double>(), std::abs(1.0 - g), 1e-12) << k;
    EXPECT_LE(std::abs(g), 0.5 + 1e-6);
  }
  for (const json& c : j["frequency_hz"]["counts"]) counted += c.get<int>();
  EXPECT_EQ(counted, 40);
  EXPECT_EQ(j["frequency_hz"]["edges"].size(), 9u);
  EXPECT_DOUBLE_EQ(j["frequency_hz"]["edges"].back().get<double>(), 10.0);  // 0.5 cycle / 0.05 s
  EXPECT_EQ(j["knobs"]["rc_phase"], 0.25);

  // A real reservoir does not turn: every frequency is 0.
  const json rc = server_->get("/api/v1/reservoir/frequencies?kind=rc&n=30").parsed();
  for (const json& f : rc["neurons"]["frequency_hz"]) EXPECT_EQ(f.get<double>(), 0.0);
  // rc_phase = 0 keeps complex weights but a real leak: no turn either.
  const json flat = server_->get("/api/v1/reservoir/frequencies?n=30&rc_phase=0").parsed();
  for (const json& f : flat["neurons"]["frequency_hz"]) EXPECT_EQ(f.get<double>(), 0.0);
}

TEST_F(ReservoirApi, KnobsAreCheckedLikeConfigKeys) {
  for (const auto& [query, field] :
       std::vector<std::pair<std::string, std::string>>{{"rc_radius=2", "rc_radius"},
                                                        {"rc_radius=0", "rc_radius"},
                                                        {"rc_leak=1.5", "rc_leak"},
                                                        {"rc_phase=-1", "rc_phase"},
                                                        {"rc_phase=x", "rc_phase"},
                                                        {"dt=0", "dt"},
                                                        {"bins=0", "bins"}}) {
    Reply r = server_->get("/api/v1/reservoir/frequencies?" + query);
    EXPECT_EQ(r.status, 400) << query << " " << r.body;
    EXPECT_EQ(r.parsed()["error"]["field"], field) << r.body;
  }
  Reply fr = server_->get("/api/v1/reservoir/free-response?n=50&rc_radius=0.5&sample=2");
  ASSERT_EQ(fr.status, 200) << fr.body;
  EXPECT_EQ(fr.parsed()["knobs"]["rc_radius"], 0.5);
  EXPECT_EQ(server_->get("/api/v1/reservoir/free-response?rc_leak=0").status, 400);
  // Sweeps take the knobs as config keys.
  Reply d = server_->post("/api/v1/datasets", tiny_dataset(40));
  ASSERT_EQ(d.status, 201);
  Reply s = server_->post("/api/v1/sweeps", {{"dataset_id", d.parsed()["id"]},
                                             {"preset", "smoke"},
                                             {"seeds", {0}},
                                             {"conditions", {"+D+A+C"}},
                                             {"config", {{"rc_leak", 1.5}}}});
  EXPECT_EQ(s.status, 400);
  EXPECT_EQ(s.parsed()["error"]["field"], "config.rc_leak") << s.body;
}

TEST_F(ReservoirApi, DatasetWristFrequenciesPerMotionAndSpeed) {
  Reply d =
      server_->post("/api/v1/datasets",
                    {{"simulator", {{"seed", 1}, {"per_condition", {1, 1, 1}}, {"steps", 300}}}});
  ASSERT_EQ(d.status, 201) << d.body;
  Reply r = server_->get("/api/v1/datasets/" + std::to_string(d.parsed()["id"].get<int64_t>()) +
                         "/frequencies");
  ASSERT_EQ(r.status, 200) << r.body;
  const json groups = r.parsed()["groups"];
  ASSERT_EQ(groups.size(), 4u);  // rotation/swinging × slow/fast
  for (const json& g : groups) {
    EXPECT_EQ(g["trajectories"], 6);  // 2 arms × 3 splits
    const double hz = g["frequency_hz"]["mean"].get<double>();
    EXPECT_GT(hz, 0.2);
    EXPECT_LT(hz, 2.0);
  }
  EXPECT_EQ(server_->get("/api/v1/datasets/99/frequencies").status, 404);
}

}  // namespace
}  // namespace phri::testing
