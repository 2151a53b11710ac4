#include "phri/checkpoint.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "phri/resume_state.h"
#include "scratch_dir.h"

namespace phri {
namespace {

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// An independent minimal safetensors reader: header length, header JSON, and per tensor its
// dtype, shape and byte range, checked to cover the data contiguously in file order.
struct RawTensor {
  std::string dtype;
  std::vector<int64_t> shape;
  std::string bytes;
};
struct RawFile {
  nlohmann::json metadata;
  std::map<std::string, RawTensor> tensors;
  std::vector<std::string> order;  // by data offset
};

RawFile parse_independently(const std::string& bytes) {
  RawFile out;
  EXPECT_GE(bytes.size(), 8u);
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[i]);
  EXPECT_EQ(n % 8, 0u) << "header padded to 8 bytes";
  EXPECT_LE(8 + n, bytes.size());
  const nlohmann::json header = nlohmann::json::parse(bytes.substr(8, n));
  const std::string data = bytes.substr(8 + n);
  std::vector<std::pair<uint64_t, std::string>> starts;
  std::map<std::string, uint64_t> ends;
  for (auto it = header.begin(); it != header.end(); ++it) {
    if (it.key() == "__metadata__") {
      out.metadata = it.value();
      continue;
    }
    RawTensor t;
    t.dtype = it.value().at("dtype").get<std::string>();
    t.shape = it.value().at("shape").get<std::vector<int64_t>>();
    const auto offsets = it.value().at("data_offsets").get<std::vector<uint64_t>>();
    EXPECT_EQ(offsets.size(), 2u);
    int64_t count = 1;
    for (int64_t d : t.shape) count *= d;
    const int size = t.dtype == "F32" ? 4 : t.dtype == "I64" ? 8 : t.dtype == "F64" ? 8 : -1;
    EXPECT_GT(size, 0) << t.dtype;
    EXPECT_EQ(offsets[1] - offsets[0], static_cast<uint64_t>(count * size)) << it.key();
    t.bytes = data.substr(offsets[0], offsets[1] - offsets[0]);
    starts.emplace_back(offsets[0], it.key());
    ends[it.key()] = offsets[1];
    out.tensors[it.key()] = t;
  }
  std::sort(starts.begin(), starts.end());
  uint64_t expected = 0;
  for (const auto& [begin, name] : starts) {
    EXPECT_EQ(begin, expected) << name;
    expected = ends[name];
    out.order.push_back(name);
  }
  EXPECT_EQ(expected, data.size());
  return out;
}

template <typename T>
std::vector<T> as(const RawTensor& t) {
  std::vector<T> v(t.bytes.size() / sizeof(T));
  std::memcpy(v.data(), t.bytes.data(), t.bytes.size());
  return v;
}

TEST(Safetensors, RoundTripAndValidation) {
  SafetensorsFile f;
  f.metadata["format"] = "x";
  const float a[6] = {1, 2, 3, 4, 5, 6};
  const int64_t b[2] = {-1, 7};
  const double c = 0.1;
  f.add_f32("a", {2, 3}, a);
  f.add_i64("b", {2}, b);
  f.add_f64("c", {}, &c);
  f.add_f32("empty", {0, 2}, nullptr);
  const std::string bytes = encode_safetensors(f);
  Result<SafetensorsFile> back = decode_safetensors(bytes);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->metadata.at("format"), "x");
  ASSERT_EQ(back->tensors.size(), 4u);
  EXPECT_EQ(back->tensors[0].name, "a");
  EXPECT_EQ(back->find("a")->shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(back->find("a")->values<float>()[5], 6.0f);
  EXPECT_EQ(back->find("b")->values<int64_t>()[0], -1);
  EXPECT_EQ(back->find("c")->values<double>()[0], 0.1);
  EXPECT_EQ(back->find("empty")->numel(), 0);

  RawFile raw = parse_independently(bytes);
  EXPECT_EQ(raw.tensors.at("a").dtype, "F32");
  EXPECT_EQ(raw.order, (std::vector<std::string>{"a", "b", "c", "empty"}));

  EXPECT_FALSE(decode_safetensors("abc").ok());
  EXPECT_FALSE(decode_safetensors(bytes.substr(0, bytes.size() - 1)).ok());
  std::string extra = bytes + "x";
  EXPECT_FALSE(decode_safetensors(extra).ok());
  std::string bad_dtype = bytes;
  bad_dtype.replace(bad_dtype.find("\"I64\""), 5, "\"Q64\"");
  EXPECT_FALSE(decode_safetensors(bad_dtype).ok());
}

TEST(Safetensors, AtomicWriteAndRead) {
  const testing::ScratchDir scratch("checkpoint-atomic");
  const std::string path = scratch.file("t.safetensors");
  SafetensorsFile f;
  const float x = 3.5f;
  f.add_f32("x", {1}, &x);
  ASSERT_TRUE(write_safetensors(path, f).ok());
  Result<SafetensorsFile> back = read_safetensors(path);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->find("x")->values<float>()[0], 3.5f);
  EXPECT_EQ(read_safetensors(path + ".missing").status().code(), Status::Code::kNotFound);
  for (const auto& e : std::filesystem::directory_iterator(scratch.path())) {
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos);
  }
}

TEST(Checkpoint, ModelTensorsFollowSpec) {
  ModelShape shape;
  shape.obs_dim = 5;
  shape.act_dim = 2;
  shape.state_dim = 3;
  shape.n_rc = 40;
  shape.hidden = 7;
  shape.history_dim = 4;
  Rng init(1), rs(2), ra(3);
  PhriModel<float> model(shape, Flags{}, init, rs, ra);
  const nlohmann::json config = {{"flags", "+D+A+C"}, {"seed", 1}, {"obs_dim", 5}};
  const testing::ScratchDir scratch("checkpoint-model");
  const std::string path = scratch.file("model.safetensors");
  ASSERT_TRUE(write_safetensors(path, model_checkpoint(model, config)).ok());

  RawFile raw = parse_independently(read_bytes(path));
  EXPECT_EQ(raw.metadata.at("format"), "phri-checkpoint/1");
  EXPECT_EQ(nlohmann::json::parse(raw.metadata.at("config").get<std::string>()), config);

  for (const char* rc : {"rc_s", "rc_a"}) {
    const Reservoir& res = std::string(rc) == "rc_s" ? model.rc_s() : model.rc_a();
    const int n_in = std::string(rc) == "rc_s" ? 3 : 2;
    for (const char* w : {"w_in", "w_rc"}) {
      const std::string base = std::string(rc) + "." + w;
      const auto& entries = std::string(w) == "w_in" ? res.w_in() : res.w_rc();
      const RawTensor& index = raw.tensors.at(base + ".index");
      EXPECT_EQ(index.dtype, "I64");
      const int64_t nnz = static_cast<int64_t>(entries.size());
      EXPECT_EQ(index.shape, (std::vector<int64_t>{nnz, 2}));
      EXPECT_EQ(raw.tensors.at(base + ".real").shape, (std::vector<int64_t>{nnz}));
      EXPECT_EQ(raw.tensors.at(base + ".imag").dtype, "F32");
      const std::vector<int64_t> idx = as<int64_t>(index);
      const std::vector<float> re = as<float>(raw.tensors.at(base + ".real"));
      const std::vector<float> im = as<float>(raw.tensors.at(base + ".imag"));
      const int64_t rows = std::string(w) == "w_in" ? n_in : 40;
      for (int64_t k = 0; k < nnz; ++k) {
        EXPECT_LT(idx[2 * k], rows);
        EXPECT_LT(idx[2 * k + 1], 40);
        if (k > 0) {  // sorted row-major
          EXPECT_TRUE(idx[2 * k - 2] < idx[2 * k] ||
                      (idx[2 * k - 2] == idx[2 * k] && idx[2 * k - 1] < idx[2 * k + 1]));
        }
        EXPECT_EQ(idx[2 * k], entries[k].row);
        EXPECT_EQ(re[k], entries[k].value.real());
        EXPECT_EQ(im[k], entries[k].value.imag());
      }
    }
    for (const char* v : {"b", "gamma"}) {
      for (const char* part : {"real", "imag"}) {
        const RawTensor& t = raw.tensors.at(std::string(rc) + "." + v + "." + part);
        EXPECT_EQ(t.dtype, "F32");
        EXPECT_EQ(t.shape, (std::vector<int64_t>{40}));
      }
    }
  }

  const std::vector<std::pair<std::string, std::vector<int64_t>>> fcn_shapes = {
      {"feat_s.0.weight", {7, 40}}, {"feat_s.0.bias", {7}},       {"feat_s.1.weight", {7}},
      {"feat_s.3.weight", {7, 7}},  {"feat_s.4.bias", {7}},       {"feat_s.6.weight", {4, 7}},
      {"feat_a.0.weight", {7, 40}}, {"prior_s.0.weight", {7, 4}}, {"prior_s.6.weight", {6, 7}},
      {"enc_s.0.weight", {7, 9}},   {"enc_s.6.bias", {6}},        {"prior_a.6.weight", {4, 7}},
      {"policy.0.weight", {7, 7}},  {"policy.6.weight", {4, 7}},  {"dyn.0.weight", {7, 5}},
      {"dyn.6.weight", {3, 7}},     {"dec.0.weight", {7, 3}},     {"dec.6.weight", {15, 7}},
      {"dec.6.bias", {15}}};
  for (const auto& [name, expected] : fcn_shapes) {
    ASSERT_TRUE(raw.tensors.count(name)) << name;
    EXPECT_EQ(raw.tensors.at(name).dtype, "F32") << name;
    EXPECT_EQ(raw.tensors.at(name).shape, expected) << name;
  }
  // 2 reservoirs × 10 tensors + 8 FCNs × 10 tensors, and values equal the model's.
  EXPECT_EQ(raw.tensors.size(), 100u);
  EXPECT_EQ(raw.order.front(), "rc_s.w_in.index");
  for (const ParameterRef<float>& p : model.parameters()) {
    const std::vector<float> v = as<float>(raw.tensors.at(p.name));
    ASSERT_EQ(static_cast<Index>(v.size()), p.size);
    for (Index i = 0; i < p.size; ++i) ASSERT_EQ(v[i], p.value[i]) << p.name;
  }
}

TEST(ResumeState, RoundTripIsExact) {
  ResumeState s;
  s.identity = {{"seed", 3}, {"flags", "+D+A+C"}};
  s.epoch = 2;
  for (int e = 1; e <= 2; ++e) {
    EpochRecord r;
    r.epoch = e;
    r.loss = 1.0 / 3.0 * e;
    r.val = {0.1 / e, 2.0 / 7.0, std::nan("")};
    r.seconds = 0.25;
    s.epochs.push_back(r);
  }
  s.parameters = {{"a.0.weight", {1.5f, -2.0f}}, {"a.0.bias", {0.1f}}};
  TensorOptimizerState<float> o;
  o.name = "a.0.weight";
  o.m = {0.1f, 0.2f};
  o.v = {0.3f, 0.4f};
  o.v_max = {0.5f, 0.6f};
  o.big_w = 9.000000000000002;
  o.k = 123;
  s.optimizer.push_back(o);
  o.name = "a.0.bias";
  o.m = o.v = o.v_max = {1e-30f};
  s.optimizer.push_back(o);
  Rng rng(77);
  rng.normal();
  s.shuffle_rng = rng.state();
  s.noise_rng = Rng(5).state();

  const testing::ScratchDir scratch("checkpoint-resume");
  const std::string path = scratch.file("resume.safetensors");
  ASSERT_TRUE(write_resume_state(path, s).ok());
  Result<ResumeState> back = read_resume_state(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->identity, s.identity);
  EXPECT_EQ(back->epoch, 2);
  ASSERT_EQ(back->epochs.size(), 2u);
  EXPECT_EQ(back->epochs[0].loss, s.epochs[0].loss);
  EXPECT_EQ(back->epochs[1].val.obs_mse, s.epochs[1].val.obs_mse);
  EXPECT_EQ(back->epochs[1].val.action_mse, s.epochs[1].val.action_mse);
  EXPECT_TRUE(std::isnan(back->epochs[1].val.policy_mse));
  ASSERT_EQ(back->parameters.size(), 2u);
  EXPECT_EQ(back->parameters[0].name, "a.0.weight");
  EXPECT_EQ(back->parameters[0].values, s.parameters[0].values);
  ASSERT_EQ(back->optimizer.size(), 2u);
  EXPECT_EQ(back->optimizer[0].v_max, s.optimizer[0].v_max);
  EXPECT_EQ(back->optimizer[0].big_w, s.optimizer[0].big_w);
  EXPECT_EQ(back->optimizer[1].k, 123);
  Rng restored(0);
  restored.restore(back->shuffle_rng);
  EXPECT_EQ(restored.normal(), rng.normal());
  EXPECT_EQ(restored.next(), rng.next());
  EXPECT_EQ(read_resume_state(path + ".none").status().code(), Status::Code::kNotFound);
}

}  // namespace
}  // namespace phri
