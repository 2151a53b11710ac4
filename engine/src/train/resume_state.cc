#include "phri/resume_state.h"

#include "phri/checkpoint.h"

namespace phri {
namespace {

constexpr const char* kFormat = "phri-resume/1";

nlohmann::json rng_json(const Rng::State& s) {
  return {{"s", s.s}, {"seed", s.seed}, {"has_spare", s.has_spare}, {"spare", s.spare}};
}

bool rng_from_json(const nlohmann::json& j, Rng::State& out) {
  if (!j.is_object() || !j.contains("s") || !j["s"].is_array() || j["s"].size() != 4 ||
      !j.contains("seed") || !j.contains("has_spare") || !j.contains("spare")) {
    return false;
  }
  for (int i = 0; i < 4; ++i) {
    if (!j["s"][i].is_number_unsigned()) return false;
    out.s[i] = j["s"][i].get<uint64_t>();
  }
  if (!j["seed"].is_number_unsigned() || !j["has_spare"].is_boolean() || !j["spare"].is_number()) {
    return false;
  }
  out.seed = j["seed"].get<uint64_t>();
  out.has_spare = j["has_spare"].get<bool>();
  out.spare = j["spare"].get<double>();
  return true;
}

Status invalid(const std::string& path, const std::string& what) {
  return Status::InvalidArgument(path + ": not a usable resume state (" + what + ")");
}

}  // namespace

std::vector<NamedTensor> copy_parameters(const std::vector<ParameterRef<float>>& params) {
  std::vector<NamedTensor> out;
  out.reserve(params.size());
  for (const ParameterRef<float>& p : params) {
    out.push_back({p.name, std::vector<float>(p.value, p.value + p.size)});
  }
  return out;
}

Status restore_parameters(const std::vector<NamedTensor>& stored,
                          const std::vector<ParameterRef<float>>& params) {
  if (stored.size() != params.size()) {
    return Status::InvalidArgument("stored parameters have " + std::to_string(stored.size()) +
                                   " tensors, the model " + std::to_string(params.size()));
  }
  for (size_t i = 0; i < params.size(); ++i) {
    if (stored[i].name != params[i].name ||
        stored[i].values.size() != static_cast<size_t>(params[i].size)) {
      return Status::InvalidArgument("stored tensor " + stored[i].name + " does not match " +
                                     params[i].name);
    }
  }
  for (size_t i = 0; i < params.size(); ++i) {
    std::copy(stored[i].values.begin(), stored[i].values.end(), params[i].value);
  }
  return Status::Ok();
}

Status write_resume_state(const std::string& path, const ResumeState& state) {
  SafetensorsFile file;
  file.metadata["format"] = kFormat;
  file.metadata["identity"] = state.identity.dump();
  file.metadata["epoch"] = std::to_string(state.epoch);
  nlohmann::json epochs = nlohmann::json::array();
  for (const EpochRecord& r : state.epochs) epochs.push_back(to_json(r));
  file.metadata["epochs"] = epochs.dump();
  file.metadata["rng"] =
      nlohmann::json{{"shuffle", rng_json(state.shuffle_rng)}, {"noise", rng_json(state.noise_rng)}}
          .dump();
  for (const NamedTensor& p : state.parameters) {
    file.add_f32("param." + p.name, {static_cast<int64_t>(p.values.size())}, p.values.data());
  }
  for (const NamedTensor& p : state.best_parameters) {
    file.add_f32("best." + p.name, {static_cast<int64_t>(p.values.size())}, p.values.data());
  }
  for (const TensorOptimizerState<float>& o : state.optimizer) {
    const std::string prefix = "opt." + o.name;
    file.add_f32(prefix + ".m", {static_cast<int64_t>(o.m.size())}, o.m.data());
    file.add_f32(prefix + ".v", {static_cast<int64_t>(o.v.size())}, o.v.data());
    file.add_f32(prefix + ".v_max", {static_cast<int64_t>(o.v_max.size())}, o.v_max.data());
    file.add_f64(prefix + ".big_w", {1}, &o.big_w);
    file.add_i64(prefix + ".k", {1}, &o.k);
  }
  return write_safetensors(path, file);
}

Result<ResumeState> read_resume_state(const std::string& path) {
  Result<SafetensorsFile> file = read_safetensors(path);
  if (!file.ok()) return file.status();
  const auto& meta = file->metadata;
  for (const char* key : {"format", "identity", "epoch", "epochs", "rng"}) {
    if (!meta.count(key)) return invalid(path, std::string("no ") + key);
  }
  if (meta.at("format") != kFormat) return invalid(path, "format " + meta.at("format"));

  ResumeState state;
  state.identity = nlohmann::json::parse(meta.at("identity"), nullptr, false);
  if (state.identity.is_discarded()) return invalid(path, "identity is not JSON");
  try {
    state.epoch = std::stoi(meta.at("epoch"));
  } catch (...) {
    return invalid(path, "bad epoch");
  }
  const nlohmann::json epochs = nlohmann::json::parse(meta.at("epochs"), nullptr, false);
  if (!epochs.is_array()) return invalid(path, "epochs is not a JSON array");
  for (const nlohmann::json& e : epochs) {
    Result<EpochRecord> r = epoch_record_from_json(e);
    if (!r.ok()) return invalid(path, r.status().message());
    state.epochs.push_back(*r);
  }
  if (state.epoch < 0 || static_cast<size_t>(state.epoch) != state.epochs.size()) {
    return invalid(path, "epoch count does not match the records");
  }
  const nlohmann::json rng = nlohmann::json::parse(meta.at("rng"), nullptr, false);
  if (!rng.is_object() || !rng.contains("shuffle") || !rng.contains("noise") ||
      !rng_from_json(rng["shuffle"], state.shuffle_rng) ||
      !rng_from_json(rng["noise"], state.noise_rng)) {
    return invalid(path, "bad rng states");
  }

  // Tensors come back in file order: parameters first, the best epoch's, then per tensor m, v,
  // v_max, big_w, k.
  for (const SafeTensor& t : file->tensors) {
    for (const auto& [prefix, out] :
         {std::pair{"param.", &state.parameters}, std::pair{"best.", &state.best_parameters}}) {
      if (t.name.rfind(prefix, 0) != 0) continue;
      if (t.dtype != DType::kF32) return invalid(path, t.name + " is not F32");
      out->push_back({t.name.substr(std::string(prefix).size()), t.values<float>()});
    }
    if (t.name.rfind("param.", 0) == 0 || t.name.rfind("best.", 0) == 0) continue;
    if (t.name.rfind("opt.", 0) != 0) return invalid(path, "unexpected tensor " + t.name);
    const size_t dot = t.name.rfind('.');
    const std::string tensor = t.name.substr(4, dot - 4), field = t.name.substr(dot + 1);
    if (state.optimizer.empty() || state.optimizer.back().name != tensor) {
      state.optimizer.emplace_back();
      state.optimizer.back().name = tensor;
    }
    TensorOptimizerState<float>& o = state.optimizer.back();
    const bool f32 = t.dtype == DType::kF32;
    if (field == "m" && f32) {
      o.m = t.values<float>();
    } else if (field == "v" && f32) {
      o.v = t.values<float>();
    } else if (field == "v_max" && f32) {
      o.v_max = t.values<float>();
    } else if (field == "big_w" && t.dtype == DType::kF64 && t.numel() == 1) {
      o.big_w = t.values<double>()[0];
    } else if (field == "k" && t.dtype == DType::kI64 && t.numel() == 1) {
      o.k = t.values<int64_t>()[0];
    } else {
      return invalid(path, "unexpected tensor " + t.name);
    }
  }
  return state;
}

}  // namespace phri
