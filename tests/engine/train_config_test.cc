#include "phri/train_config.h"

#include <gtest/gtest.h>

namespace phri {
namespace {

TEST(TrainConfig, PresetsFollowSpec) {
  Result<TrainConfig> paper = preset_config("paper");
  ASSERT_TRUE(paper.ok());
  EXPECT_EQ(paper->epochs, 100);
  EXPECT_EQ(paper->batch, 44);
  EXPECT_DOUBLE_EQ(paper->lr, 1e-4);
  EXPECT_EQ(paper->n_rc, 1000);
  EXPECT_EQ(paper->hidden, 100);
  EXPECT_EQ(paper->history_dim, 16);
  EXPECT_DOUBLE_EQ(paper->beta1, 0.1);
  EXPECT_DOUBLE_EQ(paper->beta2, 0.1);
  EXPECT_DOUBLE_EQ(paper->beta3, 1.0);
  EXPECT_EQ(paper->optimizer, "td-amsgrad");
  EXPECT_EQ(paper->state_dim, 3);

  Result<TrainConfig> quick = preset_config("quick");
  ASSERT_TRUE(quick.ok());
  EXPECT_EQ(quick->n_rc, 200);
  EXPECT_EQ(quick->hidden, 64);
  EXPECT_EQ(quick->epochs, 5);

  Result<TrainConfig> smoke = preset_config("smoke");
  ASSERT_TRUE(smoke.ok());
  EXPECT_EQ(smoke->n_rc, 50);
  EXPECT_EQ(smoke->hidden, 16);
  EXPECT_EQ(smoke->epochs, 1);

  Result<TrainConfig> bad = preset_config("huge");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(bad.status().field(), "preset");

  EXPECT_EQ(preset_num_seeds("paper"), 20);
  EXPECT_EQ(preset_num_seeds("quick"), 2);
  EXPECT_EQ(preset_num_seeds("smoke"), 1);
}

TEST(TrainConfig, OverridesSetEveryKey) {
  TrainConfig c;
  for (const char* a :
       {"epochs=3",      "batch=7",       "lr=0.002",       "n_rc=30",
        "hidden=12",     "history_dim=5", "state_dim=6",    "beta1=0.5",
        "beta2=0",       "beta3=2.5",     "optimizer=adam", "opt_beta1=0.5",
        "opt_beta2=0.9", "opt_eps=1e-6",  "opt_k_dof=2",    "opt_decay=1",
        "rc_radius=0.5", "rc_leak=0.3",   "rc_phase=0.25",  "val_open_loop_every=3"}) {
    Status s = apply_override(c, a);
    EXPECT_TRUE(s.ok()) << a << ": " << s.message();
  }
  EXPECT_EQ(c.epochs, 3);
  EXPECT_EQ(c.batch, 7);
  EXPECT_DOUBLE_EQ(c.lr, 0.002);
  EXPECT_EQ(c.n_rc, 30);
  EXPECT_EQ(c.hidden, 12);
  EXPECT_EQ(c.history_dim, 5);
  EXPECT_EQ(c.state_dim, 6);
  EXPECT_DOUBLE_EQ(c.beta1, 0.5);
  EXPECT_DOUBLE_EQ(c.beta2, 0.0);
  EXPECT_DOUBLE_EQ(c.beta3, 2.5);
  EXPECT_EQ(c.optimizer, "adam");
  EXPECT_DOUBLE_EQ(c.opt_beta1, 0.5);
  EXPECT_DOUBLE_EQ(c.opt_beta2, 0.9);
  EXPECT_DOUBLE_EQ(c.opt_eps, 1e-6);
  EXPECT_DOUBLE_EQ(c.opt_k_dof, 2.0);
  EXPECT_DOUBLE_EQ(c.opt_decay, 1.0);
  EXPECT_DOUBLE_EQ(c.rc_radius, 0.5);
  EXPECT_DOUBLE_EQ(c.rc_leak, 0.3);
  EXPECT_DOUBLE_EQ(c.rc_phase, 0.25);
  EXPECT_EQ(c.val_open_loop_every, 3);

  nlohmann::json j = to_json(c);
  EXPECT_EQ(j.size(), 20u);
  EXPECT_EQ(j["batch"], 7);
  EXPECT_EQ(j["state_dim"], 6);
  EXPECT_EQ(j["optimizer"], "adam");
  TrainConfig round;
  ASSERT_TRUE(apply_json(round, j).ok());
  EXPECT_EQ(to_json(round), j);
}

TEST(TrainConfig, BadOverridesNameTheKey) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"nonsense=1", "nonsense"},
      {"epochs=0", "epochs"},
      {"epochs=1.5", "epochs"},
      {"batch=-1", "batch"},
      {"lr=0", "lr"},
      {"lr=abc", "lr"},
      {"lr=nan", "lr"},
      {"lr=inf", "lr"},
      {"n_rc=0", "n_rc"},
      {"hidden=0", "hidden"},
      {"history_dim=0", "history_dim"},
      {"state_dim=0", "state_dim"},
      {"state_dim=33", "state_dim"},
      {"state_dim=2.5", "state_dim"},
      {"state_dim=-3", "state_dim"},
      {"beta1=-0.1", "beta1"},
      {"beta3=", "beta3"},
      {"optimizer=sgd", "optimizer"},
      {"opt_beta1=1", "opt_beta1"},
      {"opt_beta2=-0.1", "opt_beta2"},
      {"opt_eps=0", "opt_eps"},
      {"opt_k_dof=0", "opt_k_dof"},
      {"opt_decay=0", "opt_decay"},
      {"opt_decay=1.01", "opt_decay"},
      {"epochs", "epochs"},
      {"n_rc=99999999999", "n_rc"},
  };
  for (const auto& [assignment, field] : cases) {
    TrainConfig c;
    const nlohmann::json before = to_json(c);
    Status s = apply_override(c, assignment);
    EXPECT_FALSE(s.ok()) << assignment;
    EXPECT_EQ(s.code(), Status::Code::kInvalidArgument) << assignment;
    EXPECT_EQ(s.field(), field) << assignment;
    EXPECT_FALSE(s.message().empty());
    EXPECT_EQ(to_json(c), before) << assignment;
  }
}

TEST(TrainConfig, ValidateChecksConfigsBuiltInCode) {
  TrainConfig c;
  EXPECT_TRUE(validate_config(c).ok());
  c.lr = -1;
  EXPECT_EQ(validate_config(c).field(), "lr");
  c = TrainConfig();
  c.optimizer = "sgd";
  EXPECT_EQ(validate_config(c).field(), "optimizer");
  c = TrainConfig();
  c.state_dim = 0;
  EXPECT_EQ(validate_config(c).field(), "state_dim");
  c.state_dim = 33;
  EXPECT_EQ(validate_config(c).field(), "state_dim");
  for (int dim : {1, 32}) {
    c.state_dim = dim;
    EXPECT_TRUE(validate_config(c).ok()) << dim;
  }
}

TEST(TrainConfig, JsonOverridesAreAllOrNothing) {
  TrainConfig c;
  ASSERT_TRUE(apply_json(c, {{"epochs", 10}, {"lr", 0.01}}).ok());
  EXPECT_EQ(c.epochs, 10);
  EXPECT_DOUBLE_EQ(c.lr, 0.01);
  ASSERT_TRUE(apply_json(c, {{"epochs", 4.0}}).ok());
  EXPECT_EQ(c.epochs, 4);

  Status s = apply_json(c, {{"epochs", 20}, {"bogus", 1}});
  EXPECT_EQ(s.field(), "config.bogus");
  EXPECT_EQ(c.epochs, 4);
  EXPECT_EQ(apply_json(c, {{"epochs", "5"}}).field(), "config.epochs");
  EXPECT_EQ(apply_json(c, {{"epochs", 2.5}}).field(), "config.epochs");
  EXPECT_EQ(apply_json(c, {{"lr", true}}).field(), "config.lr");
  EXPECT_EQ(apply_json(c, {{"lr", -1}}).field(), "config.lr");
  EXPECT_EQ(apply_json(c, {{"optimizer", 3}}).field(), "config.optimizer");
  EXPECT_EQ(apply_json(c, {{"optimizer", "sgd"}}).field(), "config.optimizer");
  EXPECT_EQ(apply_json(c, nlohmann::json::array()).field(), "config");
}

TEST(TrainConfig, StateDimIsAKeyFromOneTo32) {
  TrainConfig c;
  ASSERT_TRUE(apply_json(c, {{"state_dim", 6}}).ok());
  EXPECT_EQ(c.state_dim, 6);
  for (const nlohmann::json& bad : {nlohmann::json(0), nlohmann::json(33), nlohmann::json(1.5),
                                    nlohmann::json("6"), nlohmann::json(nullptr)}) {
    Status s = apply_json(c, {{"state_dim", bad}});
    EXPECT_EQ(s.code(), Status::Code::kInvalidArgument) << bad;
    EXPECT_EQ(s.field(), "config.state_dim") << bad;
    EXPECT_EQ(c.state_dim, 6) << bad;
  }
  Status s = apply_override(c, "state_dim=64");
  EXPECT_NE(s.message().find("[1, 32]"), std::string::npos) << s.message();
  // A config stored before state_dim was a key (no such member) keeps the default.
  TrainConfig old;
  nlohmann::json stored = to_json(old);
  stored.erase("state_dim");
  ASSERT_TRUE(apply_json(old, stored).ok());
  EXPECT_EQ(old.state_dim, 3);
}

TEST(Flags, ParseAndPrint) {
  Result<Flags> f = parse_flags("+D-A+C");
  ASSERT_TRUE(f.ok());
  EXPECT_TRUE(f->dynamics);
  EXPECT_FALSE(f->auxiliary);
  EXPECT_TRUE(f->complex_rc);
  EXPECT_EQ(to_string(*f), "+D-A+C");
  Result<Flags> minus = parse_flags(
      "\xE2\x88\x92"
      "D+A\xE2\x88\x92"
      "C");
  ASSERT_TRUE(minus.ok());
  EXPECT_EQ(to_string(*minus), "-D+A-C");
  for (const char* bad : {"", "+D+A", "+A+D+C", "DAC", "+D+A+C+", "*D+A+C", "+d+a+c"}) {
    Result<Flags> r = parse_flags(bad);
    EXPECT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.status().field(), "flags");
  }
}

TEST(Flags, AllConditionsInTableOrder) {
  const std::vector<std::string> expected = {"-D-A-C", "-D-A+C", "-D+A-C", "-D+A+C",
                                             "+D-A-C", "+D-A+C", "+D+A-C", "+D+A+C"};
  EXPECT_EQ(all_conditions(), expected);
  for (const std::string& c : expected) {
    Result<Flags> f = parse_flags(c);
    ASSERT_TRUE(f.ok());
    EXPECT_EQ(to_string(*f), c);
  }
}

}  // namespace
}  // namespace phri
