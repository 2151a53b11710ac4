#include "phri/checkpoint.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "phri/file_io.h"

namespace phri {
namespace {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "safetensors bytes are copied as they lie in memory");

constexpr uint64_t kMaxHeader = 100u << 20;  // the reference implementation's limit

Result<DType> parse_dtype(const std::string& name) {
  for (DType d : {DType::kF32, DType::kF64, DType::kI64, DType::kU64, DType::kU8}) {
    if (name == dtype_name(d)) return d;
  }
  return Status::InvalidArgument("unsupported dtype \"" + name + "\"");
}

Status bad(const std::string& what) {
  return Status::InvalidArgument("safetensors: " + what);
}

}  // namespace

const char* dtype_name(DType dtype) {
  switch (dtype) {
    case DType::kF32:
      return "F32";
    case DType::kF64:
      return "F64";
    case DType::kI64:
      return "I64";
    case DType::kU64:
      return "U64";
    case DType::kU8:
      return "U8";
  }
  return "?";
}

int dtype_size(DType dtype) {
  switch (dtype) {
    case DType::kF32:
      return 4;
    case DType::kF64:
    case DType::kI64:
    case DType::kU64:
      return 8;
    case DType::kU8:
      return 1;
  }
  return 1;
}

int64_t SafeTensor::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

template <typename T>
std::vector<T> SafeTensor::values() const {
  std::vector<T> out(bytes.size() / sizeof(T));
  if (!out.empty()) std::memcpy(out.data(), bytes.data(), out.size() * sizeof(T));
  return out;
}
template std::vector<float> SafeTensor::values<float>() const;
template std::vector<double> SafeTensor::values<double>() const;
template std::vector<int64_t> SafeTensor::values<int64_t>() const;
template std::vector<uint64_t> SafeTensor::values<uint64_t>() const;
template std::vector<uint8_t> SafeTensor::values<uint8_t>() const;

void SafetensorsFile::add(const std::string& name, DType dtype, std::vector<int64_t> shape,
                          const void* data) {
  SafeTensor t;
  t.name = name;
  t.dtype = dtype;
  t.shape = std::move(shape);
  const size_t size = static_cast<size_t>(t.numel()) * dtype_size(dtype);
  if (size > 0) t.bytes.assign(static_cast<const char*>(data), size);
  tensors.push_back(std::move(t));
}

void SafetensorsFile::add_f32(const std::string& name, std::vector<int64_t> shape,
                              const float* data) {
  add(name, DType::kF32, std::move(shape), data);
}
void SafetensorsFile::add_f64(const std::string& name, std::vector<int64_t> shape,
                              const double* data) {
  add(name, DType::kF64, std::move(shape), data);
}
void SafetensorsFile::add_i64(const std::string& name, std::vector<int64_t> shape,
                              const int64_t* data) {
  add(name, DType::kI64, std::move(shape), data);
}
void SafetensorsFile::add_u64(const std::string& name, std::vector<int64_t> shape,
                              const uint64_t* data) {
  add(name, DType::kU64, std::move(shape), data);
}

const SafeTensor* SafetensorsFile::find(const std::string& name) const {
  for (const SafeTensor& t : tensors) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

std::string encode_safetensors(const SafetensorsFile& file) {
  nlohmann::ordered_json header = nlohmann::ordered_json::object();
  if (!file.metadata.empty()) {
    nlohmann::ordered_json meta = nlohmann::ordered_json::object();
    for (const auto& [k, v] : file.metadata) meta[k] = v;
    header["__metadata__"] = meta;
  }
  uint64_t offset = 0;
  for (const SafeTensor& t : file.tensors) {
    const uint64_t end = offset + t.bytes.size();
    header[t.name] = {
        {"dtype", dtype_name(t.dtype)}, {"shape", t.shape}, {"data_offsets", {offset, end}}};
    offset = end;
  }
  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');
  std::string out;
  out.reserve(8 + text.size() + offset);
  const uint64_t n = text.size();
  out.append(reinterpret_cast<const char*>(&n), 8);
  out += text;
  for (const SafeTensor& t : file.tensors) out += t.bytes;
  return out;
}

Result<SafetensorsFile> decode_safetensors(std::string_view bytes) {
  if (bytes.size() < 8) return bad("file shorter than its 8-byte header length");
  uint64_t n = 0;
  std::memcpy(&n, bytes.data(), 8);
  if (n > kMaxHeader || n > bytes.size() - 8) return bad("header length out of range");
  nlohmann::json header =
      nlohmann::json::parse(bytes.substr(8, n), nullptr, /*allow_exceptions=*/false);
  if (!header.is_object()) return bad("header is not a JSON object");
  const std::string_view data = bytes.substr(8 + n);

  SafetensorsFile file;
  struct Span {
    uint64_t begin, end;
    std::string name;
  };
  std::vector<Span> spans;
  for (auto it = header.begin(); it != header.end(); ++it) {
    const nlohmann::json& v = it.value();
    if (it.key() == "__metadata__") {
      if (!v.is_object()) return bad("__metadata__ is not an object");
      for (auto m = v.begin(); m != v.end(); ++m) {
        if (!m.value().is_string()) return bad("metadata value " + m.key() + " is not a string");
        file.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    const std::string where = "tensor " + it.key() + ": ";
    if (!v.is_object() || !v.contains("dtype") || !v.contains("shape") ||
        !v.contains("data_offsets")) {
      return bad(where + "needs dtype, shape and data_offsets");
    }
    if (!v["dtype"].is_string()) return bad(where + "dtype is not a string");
    Result<DType> dtype = parse_dtype(v["dtype"].get<std::string>());
    if (!dtype.ok()) return bad(where + dtype.status().message());
    SafeTensor t;
    t.name = it.key();
    t.dtype = *dtype;
    if (!v["shape"].is_array()) return bad(where + "shape is not an array");
    uint64_t count = 1;
    for (const nlohmann::json& d : v["shape"]) {
      if (!d.is_number_unsigned() || d.get<uint64_t>() > (1ull << 40)) {
        return bad(where + "bad dimension in shape");
      }
      // Checked before multiplying: [2^40, 2^24] would wrap to 0 elements.
      const uint64_t dim = d.get<uint64_t>();
      if (dim != 0 && count > (1ull << 40) / dim) return bad(where + "shape too large");
      t.shape.push_back(static_cast<int64_t>(dim));
      count *= dim;
    }
    const nlohmann::json& off = v["data_offsets"];
    if (!off.is_array() || off.size() != 2 || !off[0].is_number_unsigned() ||
        !off[1].is_number_unsigned()) {
      return bad(where + "data_offsets must be two unsigned integers");
    }
    const uint64_t begin = off[0].get<uint64_t>(), end = off[1].get<uint64_t>();
    if (begin > end || end > data.size()) return bad(where + "data_offsets out of range");
    if (end - begin != count * dtype_size(t.dtype)) {
      return bad(where + "byte length does not match dtype and shape");
    }
    t.bytes.assign(data.substr(begin, end - begin));
    spans.push_back({begin, end, t.name});
    file.tensors.push_back(std::move(t));
  }
  // The tensors must cover the data exactly, without holes or overlaps.
  std::vector<size_t> order(spans.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return spans[a].begin != spans[b].begin ? spans[a].begin < spans[b].begin
                                            : spans[a].end < spans[b].end;
  });
  uint64_t expected = 0;
  for (size_t i : order) {
    if (spans[i].begin != expected)
      return bad("tensor " + spans[i].name + " leaves a hole or overlaps");
    expected = spans[i].end;
  }
  if (expected != data.size()) return bad("data has bytes no tensor covers");
  // Restore the file order (data order), which is the writer's order.
  std::vector<SafeTensor> ordered;
  ordered.reserve(order.size());
  for (size_t i : order) ordered.push_back(std::move(file.tensors[i]));
  file.tensors = std::move(ordered);
  return file;
}

namespace {

void add_sparse(SafetensorsFile& file, const std::string& name,
                const std::vector<SparseEntry>& entries) {
  const int64_t nnz = static_cast<int64_t>(entries.size());
  std::vector<int64_t> index;
  std::vector<float> re, im;
  index.reserve(2 * entries.size());
  re.reserve(entries.size());
  im.reserve(entries.size());
  for (const SparseEntry& e : entries) {
    index.push_back(e.row);
    index.push_back(e.col);
    re.push_back(e.value.real());
    im.push_back(e.value.imag());
  }
  file.add_i64(name + ".index", {nnz, 2}, index.data());
  file.add_f32(name + ".real", {nnz}, re.data());
  file.add_f32(name + ".imag", {nnz}, im.data());
}

void add_dense(SafetensorsFile& file, const std::string& name, const std::vector<cfloat>& v) {
  std::vector<float> re, im;
  for (const cfloat& x : v) {
    re.push_back(x.real());
    im.push_back(x.imag());
  }
  const int64_t n = static_cast<int64_t>(v.size());
  file.add_f32(name + ".real", {n}, re.data());
  file.add_f32(name + ".imag", {n}, im.data());
}

void add_reservoir(SafetensorsFile& file, const std::string& name, const Reservoir& rc) {
  add_sparse(file, name + ".w_in", rc.w_in());
  add_sparse(file, name + ".w_rc", rc.w_rc());
  add_dense(file, name + ".b", rc.bias());
  add_dense(file, name + ".gamma", rc.gamma());
}

}  // namespace

SafetensorsFile model_checkpoint(PhriModel<float>& model, const nlohmann::json& config) {
  SafetensorsFile file;
  file.metadata["format"] = "phri-checkpoint/1";
  file.metadata["config"] = config.dump();
  add_reservoir(file, "rc_s", model.rc_s());
  add_reservoir(file, "rc_a", model.rc_a());
  for (const ParameterRef<float>& p : model.parameters()) file.add_f32(p.name, p.shape, p.value);
  return file;
}

namespace {

Status same_reservoir(const SafetensorsFile& file, const std::string& name, const Reservoir& r) {
  for (const char* part : {"real", "imag"}) {
    const SafeTensor* t = file.find(name + ".gamma." + part);
    if (t == nullptr || t->dtype != DType::kF32 || t->numel() != r.size()) {
      return Status::InvalidArgument("the checkpoint has no " + name + ".gamma." + part + " of " +
                                     std::to_string(r.size()) + " values");
    }
    const std::vector<float> stored = t->values<float>();
    for (int j = 0; j < r.size(); ++j) {
      const float drawn = part[0] == 'r' ? r.gamma()[j].real() : r.gamma()[j].imag();
      if (stored[j] != drawn) {
        return Status::InvalidArgument(name +
                                       ": the stored reservoir is not the one its seed draws");
      }
    }
  }
  return Status::Ok();
}

Result<int> config_int(const nlohmann::json& config, const char* key) {
  if (!config.contains(key) || !config[key].is_number_integer()) {
    return Status::InvalidArgument(std::string("the checkpoint's config has no integer ") + key);
  }
  return config[key].get<int>();
}

}  // namespace

Result<CheckpointModel> model_from_checkpoint(const SafetensorsFile& file) {
  auto format = file.metadata.find("format");
  auto text = file.metadata.find("config");
  if (format == file.metadata.end() || format->second != "phri-checkpoint/1" ||
      text == file.metadata.end()) {
    return Status::InvalidArgument("not a phri checkpoint (format phri-checkpoint/1)");
  }
  nlohmann::json config = nlohmann::json::parse(text->second, nullptr, false);
  if (!config.is_object()) return Status::InvalidArgument("the checkpoint's config is not JSON");
  ModelShape shape;
  int* fields[] = {&shape.obs_dim, &shape.act_dim, &shape.state_dim,
                   &shape.n_rc,    &shape.hidden,  &shape.history_dim};
  const char* keys[] = {"obs_dim", "act_dim", "state_dim", "n_rc", "hidden", "history_dim"};
  for (size_t i = 0; i < std::size(keys); ++i) {
    Result<int> v = config_int(config, keys[i]);
    if (!v.ok()) return v.status();
    *fields[i] = *v;
  }
  // Reservoir knobs: checkpoints written before they existed have the defaults.
  for (const auto& [key, knob] :
       {std::pair{"rc_radius", &shape.knobs.radius}, std::pair{"rc_leak", &shape.knobs.leak},
        std::pair{"rc_phase", &shape.knobs.phase}}) {
    if (!config.contains(key)) continue;
    if (!config[key].is_number()) {
      return Status::InvalidArgument(std::string("the checkpoint's config has a non-number ") +
                                     key);
    }
    *knob = config[key].get<double>();
  }
  if (!config.contains("flags") || !config["flags"].is_string() || !config.contains("seed") ||
      !config["seed"].is_number_unsigned()) {
    return Status::InvalidArgument("the checkpoint's config needs flags and seed");
  }
  Result<Flags> flags = parse_flags(config["flags"].get<std::string>());
  if (!flags.ok()) return flags.status();
  CheckpointModel out{job_model<float>(shape, *flags, config["seed"].get<uint64_t>()), config};
  for (const auto& [name, r] : {std::pair<std::string, const Reservoir*>{"rc_s", &out.model.rc_s()},
                                {"rc_a", &out.model.rc_a()}}) {
    Status s = same_reservoir(file, name, *r);
    if (!s.ok()) return s;
  }
  for (const ParameterRef<float>& p : out.model.parameters()) {
    const SafeTensor* t = file.find(p.name);
    if (t == nullptr || t->dtype != DType::kF32 || t->shape != p.shape) {
      return Status::InvalidArgument("the checkpoint has no F32 tensor " + p.name +
                                     " of the model's shape");
    }
    std::memcpy(p.value, t->bytes.data(), static_cast<size_t>(p.size) * sizeof(float));
  }
  return out;
}

Status write_safetensors(const std::string& path, const SafetensorsFile& file) {
  return write_file_atomic(path, encode_safetensors(file));
}

Result<SafetensorsFile> read_safetensors(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return Status::NotFound(path + ": file not found");
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::IoError(path + ": cannot open for reading");
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) return Status::IoError(path + ": " + ec.message());
  // The header length first: a file that is not safetensors is refused before it is read.
  uint64_t n = 0;
  if (size >= 8 && in.read(reinterpret_cast<char*>(&n), 8) && (n > kMaxHeader || n > size - 8)) {
    return Status::InvalidArgument(path + ": safetensors: header length out of range");
  }
  // Read once into a buffer of the file's size (no stream buffer growing and copied).
  std::string bytes(static_cast<size_t>(size), '\0');
  in.clear();
  in.seekg(0);
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (in.bad() || static_cast<uintmax_t>(in.gcount()) != size) {
    return Status::IoError(path + ": read error");
  }
  Result<SafetensorsFile> file = decode_safetensors(bytes);
  if (!file.ok()) return Status::InvalidArgument(path + ": " + file.status().message());
  return file;
}

}  // namespace phri
