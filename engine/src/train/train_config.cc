#include "phri/train_config.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <functional>

namespace phri {
namespace {

enum class Bound { kClosed, kOpen, kNone };

// One config key: its row of the key table, how to check and store a value, and how to read
// it back.
struct KeySpec {
  const char* name;
  const char* meaning;
  bool integer;  // int-valued key (else real, except "optimizer")
  Bound lo_kind, hi_kind;
  double lo, hi;
  std::function<Status(TrainConfig&, double)> set_number;  // null for "optimizer"
  std::function<nlohmann::json(const TrainConfig&)> get;
};

const std::vector<std::string>& optimizer_names() {
  static const std::vector<std::string> names = {"td-amsgrad", "adam"};
  return names;
}

Status out_of_range(const char* key, const std::string& rule) {
  return Status::InvalidArgument(std::string(key) + " must be " + rule);
}

std::string number_text(double v) {
  std::string text = std::to_string(v);
  text.erase(text.find_last_not_of('0') + 1);
  if (!text.empty() && text.back() == '.') text.pop_back();
  return text;
}

// "[0, 1)" from the bounds of a real key bounded on both sides.
std::string interval_text(Bound lo_kind, double lo, Bound hi_kind, double hi) {
  return std::string(lo_kind == Bound::kClosed ? "[" : "(") + number_text(lo) + ", " +
         number_text(hi) + (hi_kind == Bound::kClosed ? "]" : ")");
}

template <typename T>
std::function<nlohmann::json(const TrainConfig&)> getter(T TrainConfig::*member) {
  return [=](const TrainConfig& c) { return nlohmann::json(c.*member); };
}

// Bounds keep a request from asking for more memory or time than any sensible job needs.
KeySpec int_key(const char* key, const char* meaning, int TrainConfig::*member, long lo, long hi) {
  auto set = [=](TrainConfig& c, double v) {
    if (v < static_cast<double>(lo) || v > static_cast<double>(hi)) {
      return out_of_range(key,
                          "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    c.*member = static_cast<int>(v);
    return Status::Ok();
  };
  return {key,
          meaning,
          true,
          Bound::kClosed,
          Bound::kClosed,
          static_cast<double>(lo),
          static_cast<double>(hi),
          set,
          getter(member)};
}

// A real key: finite, with a lower bound and either an upper one or none.
KeySpec real_key(const char* key, const char* meaning, double TrainConfig::*member, Bound lo_kind,
                 double lo, Bound hi_kind = Bound::kNone, double hi = 0) {
  const std::string rule = hi_kind == Bound::kNone
                               ? std::string("a finite number ") +
                                     (lo_kind == Bound::kClosed ? ">= " : "> ") + number_text(lo)
                               : "in " + interval_text(lo_kind, lo, hi_kind, hi);
  auto set = [=](TrainConfig& c, double v) {
    const bool lo_ok = lo_kind == Bound::kNone || (lo_kind == Bound::kClosed ? v >= lo : v > lo);
    const bool hi_ok = hi_kind == Bound::kNone || (hi_kind == Bound::kClosed ? v <= hi : v < hi);
    if (!std::isfinite(v) || !lo_ok || !hi_ok) return out_of_range(key, rule);
    c.*member = v;
    return Status::Ok();
  };
  return {key, meaning, false, lo_kind, hi_kind, lo, hi, set, getter(member)};
}

const std::vector<KeySpec>& key_specs() {
  using C = TrainConfig;
  const Bound open = Bound::kOpen;
  const Bound closed = Bound::kClosed;
  static const std::vector<KeySpec> specs = {
      int_key("epochs", "epochs", &C::epochs, 1, 100000),
      int_key("batch", "trajectories per batch", &C::batch, 1, 100000),
      real_key("lr", "learning rate α", &C::lr, open, 0),
      int_key("n_rc", "neurons per reservoir N", &C::n_rc, 1, 10000),
      int_key("hidden", "FCN width H", &C::hidden, 1, 4096),
      int_key("history_dim", "width F of feat_s, feat_a", &C::history_dim, 1, 4096),
      int_key("state_dim", "dimension of s", &C::state_dim, 1, 32),
      int_key("val_open_loop_every",
              "the validation's open-loop errors every this many epochs, and at the last",
              &C::val_open_loop_every, 1, 100000),
      real_key("beta1", "β1, state KL weight", &C::beta1, closed, 0),
      real_key("beta2", "β2, policy KL weight", &C::beta2, closed, 0),
      real_key("beta3", "β3, auxiliary policy likelihood weight", &C::beta3, closed, 0),
      {"optimizer", "the optimizer (td-AmsGrad or Adam)", false, Bound::kNone, Bound::kNone, 0, 0,
       nullptr, getter(&C::optimizer)},
      real_key("opt_beta1", "optimizer β1", &C::opt_beta1, closed, 0, open, 1),
      real_key("opt_beta2", "optimizer β2", &C::opt_beta2, closed, 0, open, 1),
      real_key("opt_eps", "optimizer ε", &C::opt_eps, open, 0),
      real_key("opt_k_dof", "k_dof of ν = k_dof·d", &C::opt_k_dof, open, 0),
      real_key("opt_decay", "λ of the decaying maximum", &C::opt_decay, open, 0, closed, 1),
      real_key("rc_radius", "spectral radius of w_rc", &C::rc_radius, open, 0, open, 2),
      real_key("rc_leak", "largest leak magnitude, |γ| ~ U(0, rc_leak]", &C::rc_leak, open, 0,
               closed, 1),
      real_key("rc_phase", "fraction of CRC's phase bound", &C::rc_phase, closed, 0, closed, 1),
  };
  return specs;
}

// The allowed values as the key table writes them.
std::string range_text(const KeySpec& spec) {
  if (spec.set_number == nullptr) return optimizer_names()[0] + " or " + optimizer_names()[1];
  if (spec.integer) {
    return "integer " + number_text(spec.lo) + " \u2026 " + number_text(spec.hi);
  }
  if (spec.hi_kind == Bound::kNone) {
    return std::string("finite, ") + (spec.lo_kind == Bound::kClosed ? "\u2265 " : "> ") +
           number_text(spec.lo);
  }
  return interval_text(spec.lo_kind, spec.lo, spec.hi_kind, spec.hi);
}

ConfigKeyInfo key_info(const KeySpec& spec) {
  ConfigKeyInfo info;
  info.name = spec.name;
  info.meaning = spec.meaning;
  info.kind = spec.set_number == nullptr ? "enum" : spec.integer ? "integer" : "real";
  info.default_value = spec.get(TrainConfig{});
  info.range = range_text(spec);
  if (spec.set_number == nullptr) {
    info.values = optimizer_names();
    return info;
  }
  const auto bound = [&](Bound kind, double v) {
    if (kind == Bound::kNone) return nlohmann::json(nullptr);
    return spec.integer ? nlohmann::json(static_cast<long>(v)) : nlohmann::json(v);
  };
  info.minimum = bound(spec.lo_kind, spec.lo);
  info.maximum = bound(spec.hi_kind, spec.hi);
  info.exclusive_minimum = spec.lo_kind == Bound::kOpen;
  info.exclusive_maximum = spec.hi_kind == Bound::kOpen;
  return info;
}

const KeySpec* find_key(const std::string& name) {
  for (const KeySpec& spec : key_specs()) {
    if (name == spec.name) return &spec;
  }
  return nullptr;
}

Status set_optimizer(TrainConfig& config, const std::string& name) {
  const std::vector<std::string>& names = optimizer_names();
  if (std::find(names.begin(), names.end(), name) == names.end()) {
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

std::vector<ConfigKeyInfo> config_keys() {
  std::vector<ConfigKeyInfo> out;
  for (const KeySpec& spec : key_specs()) out.push_back(key_info(spec));
  return out;
}

nlohmann::json to_json(const ConfigKeyInfo& key) {
  nlohmann::json out = {{"name", key.name},
                        {"meaning", key.meaning},
                        {"kind", key.kind},
                        {"default", key.default_value},
                        {"range", key.range}};
  if (!key.minimum.is_null()) {
    out["minimum"] = key.minimum;
    out["exclusive_minimum"] = key.exclusive_minimum;
  }
  if (!key.maximum.is_null()) {
    out["maximum"] = key.maximum;
    out["exclusive_maximum"] = key.exclusive_maximum;
  }
  if (!key.values.empty()) out["values"] = key.values;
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

ModelShape model_shape(const TrainConfig& config, int obs_dim, int act_dim) {
  ModelShape shape;
  shape.obs_dim = obs_dim;
  shape.act_dim = act_dim;
  shape.state_dim = config.state_dim;
  shape.n_rc = config.n_rc;
  shape.hidden = config.hidden;
  shape.history_dim = config.history_dim;
  shape.knobs.radius = config.rc_radius;
  shape.knobs.leak = config.rc_leak;
  shape.knobs.phase = config.rc_phase;
  return shape;
}

}  // namespace phri
