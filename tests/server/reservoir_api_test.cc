// The reservoir analysis routes with knobs: natural frequencies and decays against a hand
// computation from the drawn leaks, refusals naming the knob, a dataset's wrist frequencies, and
// the memory measures (route and CLI) against the engine's.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <fstream>
#include <string>

#include "phri/reservoir.h"
#include "phri/reservoir_memory.h"
#include "phri/rng.h"
#include "phri_binary.h"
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

TEST_F(ReservoirApi, MemoryIsTheEnginesAtTheKnobs) {
  for (const char* kind : {"rc", "crc"}) {
    Reply r = server_->get(std::string("/api/v1/reservoir/memory?kind=") + kind +
                           "&n=30&seed=4&rc_radius=0.5&rc_leak=0.3&rc_phase=0.25");
    ASSERT_EQ(r.status, 200) << r.body;
    const json j = r.parsed();
    ReservoirMemoryOptions o;
    o.n = 30;
    o.complex = std::string(kind) == "crc";
    o.seed = 4;
    o.knobs = {0.5, 0.3, 0.25};
    Result<ReservoirMemory> m = reservoir_memory(o);
    ASSERT_TRUE(m.ok());
    EXPECT_EQ(j["kind"], kind);
    EXPECT_EQ(j["knobs"]["rc_leak"], 0.3);
    EXPECT_EQ(j["r2"].get<std::vector<double>>(), m->memory.r2);
    EXPECT_EQ(j["memory_capacity"].get<double>(), m->memory.capacity);
    EXPECT_EQ(j["echo"]["distance"].size(), size_t(MemoryProtocol::kEchoSteps + 1));
    if (m->echo.steps) {
      EXPECT_EQ(j["echo"]["steps"], *m->echo.steps);
    } else {
      EXPECT_TRUE(j["echo"]["steps"].is_null());
    }
    EXPECT_EQ(j["linear_radius"].get<double>(), m->linear_radius);
    EXPECT_EQ(j["protocol"]["max_delay"], MemoryProtocol::kMaxDelay);
  }
}

TEST_F(ReservoirApi, MemoryRefusesBadParametersByName) {
  for (const auto& [query, field] :
       std::vector<std::pair<std::string, std::string>>{{"n=0", "n"},
                                                        {"n=1001", "n"},
                                                        {"n=x", "n"},
                                                        {"seed=-1", "seed"},
                                                        {"seed=x", "seed"},
                                                        {"kind=quantum", "kind"},
                                                        {"rc_radius=2", "rc_radius"},
                                                        {"rc_leak=0", "rc_leak"},
                                                        {"rc_phase=1.5", "rc_phase"},
                                                        {"inputs=3", "inputs"}}) {
    Reply r = server_->get("/api/v1/reservoir/memory?" + query);
    EXPECT_EQ(r.status, 400) << query << " " << r.body;
    EXPECT_EQ(r.parsed()["error"]["field"], field) << query << " " << r.body;
  }
}

TEST(ReservoirCli, MemoryAndFreeResponseTakeTheKnobs) {
  const std::string phri = phri_binary();
  CommandResult m = run_shell(phri +
                                  " reservoir --memory --real --n 20 --seed 3 --rc-radius 0.5 "
                                  "--rc-leak 0.3 --rc-phase 0.25",
                              "/dev/null");
  ASSERT_EQ(m.code, 0) << m.out;
  const json line = json::parse(m.out);
  ReservoirMemoryOptions o;
  o.n = 20;
  o.complex = false;
  o.seed = 3;
  o.knobs = {0.5, 0.3, 0.25};
  Result<ReservoirMemory> engine = reservoir_memory(o);
  ASSERT_TRUE(engine.ok());
  EXPECT_DOUBLE_EQ(line["memory_capacity"].get<double>(), engine->memory.capacity);
  EXPECT_EQ(line["r2"].size(), size_t(MemoryProtocol::kMaxDelay));
  EXPECT_EQ(line["knobs"]["rc_radius"], 0.5);
  // --out writes the curves: a row per delay and per step, after the header.
  ScratchDir dir("reservoir-cli");
  const std::string out = (dir.path() / "memory").string();
  CommandResult written =
      run_shell(phri + " reservoir --memory --complex --n 20 --out " + out, "/dev/null");
  ASSERT_EQ(written.code, 0) << written.out;
  const auto rows = [](const std::string& path) {
    std::ifstream in(path);
    int count = 0;
    for (std::string row; std::getline(in, row);) ++count;
    return count;
  };
  EXPECT_EQ(rows(out + "/memory.csv"), MemoryProtocol::kMaxDelay + 1);
  EXPECT_EQ(rows(out + "/echo.csv"), MemoryProtocol::kEchoSteps + 2);
  // The free response at the knobs: the line says which.
  CommandResult fr = run_shell(phri + " reservoir --complex --n 20 --rc-phase 0", "/dev/null");
  ASSERT_EQ(fr.code, 0) << fr.out;
  EXPECT_EQ(json::parse(fr.out)["knobs"]["rc_phase"], 0.0);
  // Bad knobs and --inputs with --memory are refused by the flag's name.
  CommandResult bad = run_shell(phri + " reservoir --real --rc-leak 2");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.out.find("--rc-leak"), std::string::npos) << bad.out;
  CommandResult inputs = run_shell(phri + " reservoir --memory --real --n 20 --inputs 3");
  EXPECT_EQ(inputs.code, 2);
  EXPECT_NE(inputs.out.find("--inputs"), std::string::npos) << inputs.out;
}

}  // namespace
}  // namespace phri::testing
