#include "phri/train_config.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <functional>

namespace phri {
namespace {

// One config key: how to check and store a value, and how to read it back.
struct KeySpec {
  const char* name;
  bool integer;  // int-valued key (else real, except "optimizer")
  std::function<Status(TrainConfig&, double)> set_number;
  std::function<nlohmann::json(const TrainConfig&)> get;
};

Status out_of_range(const char* key, const std::string& rule) {
  return Status::InvalidArgument(std::string(key) + " must be " + rule);
}

// Bounds keep a request from asking for more memory or time than any sensible job needs.
std::function<Status(TrainConfig&, double)> int_key(int TrainConfig::*member, const char* key,
                                                    long lo, long hi) {
  return [=](TrainConfig& c, double v) {
    if (v < static_cast<double>(lo) || v > static_cast<double>(hi)) {
      return out_of_range(key,
                          "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    c.*member = static_cast<int>(v);
    return Status::Ok();
  };
}

enum class Bound { kClosed, kOpen, kNone };

std::function<Status(TrainConfig&, double)> real_key(double TrainConfig::*member, const char* key,
                                                     Bound lo_kind, double lo, Bound hi_kind,
                                                     double hi, const std::string& rule) {
  return [=](TrainConfig& c, double v) {
    const bool lo_ok = lo_kind == Bound::kNone || (lo_kind == Bound::kClosed ? v >= lo : v > lo);
    const bool hi_ok = hi_kind == Bound::kNone || (hi_kind == Bound::kClosed ? v <= hi : v < hi);
    if (!std::isfinite(v) || !lo_ok || !hi_ok) return out_of_range(key, rule);
    c.*member = v;
    return Status::Ok();
  };
}

template <typename T>
std::function<nlohmann::json(const TrainConfig&)> getter(T TrainConfig::*member) {
  return [=](const TrainConfig& c) { return nlohmann::json(c.*member); };
}

const std::vector<KeySpec>& key_specs() {
  using C = TrainConfig;
  static const std::vector<KeySpec> specs = {
      {"epochs", true, int_key(&C::epochs, "epochs", 1, 100000), getter(&C::epochs)},
      {"batch", true, int_key(&C::batch, "batch", 1, 100000), getter(&C::batch)},
      {"lr", false, real_key(&C::lr, "lr", Bound::kOpen, 0, Bound::kNone, 0, "a finite number > 0"),
       getter(&C::lr)},
      {"n_rc", true, int_key(&C::n_rc, "n_rc", 1, 10000), getter(&C::n_rc)},
      {"hidden", true, int_key(&C::hidden, "hidden", 1, 4096), getter(&C::hidden)},
      {"history_dim", true, int_key(&C::history_dim, "history_dim", 1, 4096),
       getter(&C::history_dim)},
      {"state_dim", true, int_key(&C::state_dim, "state_dim", 1, 32), getter(&C::state_dim)},
      {"val_open_loop_every", true,
       int_key(&C::val_open_loop_every, "val_open_loop_every", 1, 100000),
       getter(&C::val_open_loop_every)},
      {"beta1", false,
       real_key(&C::beta1, "beta1", Bound::kClosed, 0, Bound::kNone, 0, "a finite number >= 0"),
       getter(&C::beta1)},
      {"beta2", false,
       real_key(&C::beta2, "beta2", Bound::kClosed, 0, Bound::kNone, 0, "a finite number >= 0"),
       getter(&C::beta2)},
      {"beta3", false,
       real_key(&C::beta3, "beta3", Bound::kClosed, 0, Bound::kNone, 0, "a finite number >= 0"),
       getter(&C::beta3)},
      {"optimizer", false, nullptr, getter(&C::optimizer)},
      {"opt_beta1", false,
       real_key(&C::opt_beta1, "opt_beta1", Bound::kClosed, 0, Bound::kOpen, 1, "in [0, 1)"),
       getter(&C::opt_beta1)},
      {"opt_beta2", false,
       real_key(&C::opt_beta2, "opt_beta2", Bound::kClosed, 0, Bound::kOpen, 1, "in [0, 1)"),
       getter(&C::opt_beta2)},
      {"opt_eps", false,
       real_key(&C::opt_eps, "opt_eps", Bound::kOpen, 0, Bound::kNone, 0, "a finite number > 0"),
       getter(&C::opt_eps)},
      {"opt_k_dof", false,
       real_key(&C::opt_k_dof, "opt_k_dof", Bound::kOpen, 0, Bound::kNone, 0,
                "a finite number > 0"),
       getter(&C::opt_k_dof)},
      {"opt_decay", false,
       real_key(&C::opt_decay, "opt_decay", Bound::kOpen, 0, Bound::kClosed, 1, "in (0, 1]"),
       getter(&C::opt_decay)},
      {"rc_radius", false,
       real_key(&C::rc_radius, "rc_radius", Bound::kOpen, 0, Bound::kOpen, 2, "in (0, 2)"),
       getter(&C::rc_radius)},
      {"rc_leak", false,
       real_key(&C::rc_leak, "rc_leak", Bound::kOpen, 0, Bound::kClosed, 1, "in (0, 1]"),
       getter(&C::rc_leak)},
      {"rc_phase", false,
       real_key(&C::rc_phase, "rc_phase", Bound::kClosed, 0, Bound::kClosed, 1, "in [0, 1]"),
       getter(&C::rc_phase)},
  };
  return specs;
}

const KeySpec* find_key(const std::string& name) {
  for (const KeySpec& spec : key_specs()) {
    if (name == spec.name) return &spec;
  }
  return nullptr;
}

Status set_optimizer(TrainConfig& config, const std::string& name) {
  if (name != "td-amsgrad" && name != "adam") {
    return Status::InvalidArgument("optimizer must be \"td-amsgrad\" or \"adam\", not \"" + name +
                                   "\"");
  }
  config.optimizer = name;
  return Status::Ok();
}

// Parses the whole of text as a number; integers must have no fraction or exponent part.
bool parse_number(const std::string& text, bool integer, double& out) {
  if (text.empty() || std::isspace(static_cast<unsigned char>(text[0]))) return false;
  char* end = nullptr;
  errno = 0;
  if (integer) {
    const long long v = std::strtoll(text.c_str(), &end, 10);
    if (errno != 0 || end != text.c_str() + text.size()) return false;
    out = static_cast<double>(v);
    return true;
  }
  const double v = std::strtod(text.c_str(), &end);
  if (errno != 0 || end != text.c_str() + text.size()) return false;
  out = v;
  return true;
}

}  // namespace

std::string config_key_names() {
  std::string out;
  for (const KeySpec& spec : key_specs()) {
    if (!out.empty()) out += ", ";
    out += spec.name;
  }
  return out;
}

Result<TrainConfig> preset_config(const std::string& name) {
  TrainConfig config;  // the paper's values (docs/model.md#training)
  if (name == "paper") return config;
  if (name == "quick") {
    config.n_rc = 200;
    config.hidden = 64;
    config.epochs = 5;
    return config;
  }
  if (name == "smoke") {
    config.n_rc = 50;
    config.hidden = 16;
    config.epochs = 1;
    return config;
  }
  return Status::InvalidArgument("unknown preset \"" + name + "\" (expected paper, quick or smoke)")
      .with_field("preset");
}

int preset_num_seeds(const std::string& name) {
  if (name == "paper") return 20;
  if (name == "quick") return 2;
  return 1;
}

Status apply_override(TrainConfig& config, const std::string& assignment) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos) {
    return Status::InvalidArgument("expected key=value, got \"" + assignment + "\"")
        .with_field(assignment);
  }
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  const KeySpec* spec = find_key(key);
  if (spec == nullptr) {
    return Status::InvalidArgument("unknown config key \"" + key +
                                   "\" (known: " + config_key_names() + ")")
        .with_field(key);
  }
  if (spec->set_number == nullptr) return set_optimizer(config, value).with_field(key);
  double number = 0;
  if (!parse_number(value, spec->integer, number)) {
    return Status::InvalidArgument(key + " must be " + (spec->integer ? "an integer" : "a number") +
                                   ", not \"" + value + "\"")
        .with_field(key);
  }
  return spec->set_number(config, number).with_field(key);
}

Status apply_json(TrainConfig& config, const nlohmann::json& overrides) {
  if (!overrides.is_object()) {
    return Status::InvalidArgument("config must be a JSON object").with_field("config");
  }
  TrainConfig updated = config;  // all or nothing
  for (auto it = overrides.begin(); it != overrides.end(); ++it) {
    const std::string field = "config." + it.key();
    const KeySpec* spec = find_key(it.key());
    if (spec == nullptr) {
      return Status::InvalidArgument("unknown config key \"" + it.key() +
                                     "\" (known: " + config_key_names() + ")")
          .with_field(field);
    }
    const nlohmann::json& v = it.value();
    if (spec->set_number == nullptr) {
      if (!v.is_string()) {
        return Status::InvalidArgument(it.key() + " must be a string").with_field(field);
      }
      Status s = set_optimizer(updated, v.get<std::string>());
      if (!s.ok()) return s.with_field(field);
      continue;
    }
    const bool is_int = v.is_number_integer();
    const bool integral_float = v.is_number_float() && std::isfinite(v.get<double>()) &&
                                std::floor(v.get<double>()) == v.get<double>();
    if (spec->integer ? !(is_int || integral_float) : !v.is_number()) {
      return Status::InvalidArgument(it.key() + " must be " +
                                     (spec->integer ? "an integer" : "a number"))
          .with_field(field);
    }
    Status s = spec->set_number(updated, v.get<double>());
    if (!s.ok()) return s.with_field(field);
  }
  config = updated;
  return Status::Ok();
}

Status validate_config(const TrainConfig& config) {
  TrainConfig scratch = config;
  for (const KeySpec& spec : key_specs()) {
    const nlohmann::json value = spec.get(config);
    Status s = spec.set_number == nullptr ? set_optimizer(scratch, value.get<std::string>())
                                          : spec.set_number(scratch, value.get<double>());
    if (!s.ok()) return s.with_field(spec.name);
  }
  return Status::Ok();
}

nlohmann::json to_json(const TrainConfig& config) {
  nlohmann::json out = nlohmann::json::object();
  for (const KeySpec& spec : key_specs()) out[spec.name] = spec.get(config);
  return out;
}

Result<Flags> parse_flags(const std::string& text) {
  // Accepts the ASCII '-' and the typographic minus U+2212 the paper prints.
  std::string ascii;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text.compare(i, 3, "\xE2\x88\x92") == 0) {
      ascii += '-';
      i += 2;
    } else {
      ascii += text[i];
    }
  }
  const char letters[3] = {'D', 'A', 'C'};
  bool on[3] = {false, false, false};
  bool valid = ascii.size() == 6;
  for (int k = 0; valid && k < 3; ++k) {
    const char sign = ascii[2 * k];
    valid = (sign == '+' || sign == '-') && ascii[2 * k + 1] == letters[k];
    on[k] = sign == '+';
  }
  if (!valid) {
    return Status::InvalidArgument("bad flags \"" + text +
                                   "\": expected a sign (+ or -) before each of D, A, C in "
                                   "that order, e.g. +D+A+C")
        .with_field("flags");
  }
  Flags flags;
  flags.dynamics = on[0];
  flags.auxiliary = on[1];
  flags.complex_rc = on[2];
  return flags;
}

std::string to_string(const Flags& flags) {
  std::string out;
  out += flags.dynamics ? "+D" : "-D";
  out += flags.auxiliary ? "+A" : "-A";
  out += flags.complex_rc ? "+C" : "-C";
  return out;
}

std::vector<std::string> all_conditions() {
  std::vector<std::string> out;
  for (int code = 0; code < 8; ++code) {
    Flags flags;
    flags.dynamics = (code & 4) != 0;
    flags.auxiliary = (code & 2) != 0;
    flags.complex_rc = (code & 1) != 0;
    out.push_back(to_string(flags));
  }
  return out;
}

}  // namespace phri
