// Safetensors files (docs/formats.md#model-checkpoint): an 8-byte little-endian header length, a
// JSON header naming each tensor's dtype, shape and [begin, end) byte offsets, an optional
// "__metadata__" object of strings, then the raw little-endian tensor bytes, contiguous and in
// header order. Used for model checkpoints (loadable by safetensors.torch.load_file) and for the
// resume state. Plain values; no shared state.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "phri/phri_model.h"
#include "phri/status.h"

namespace phri {

enum class DType { kF32, kF64, kI64, kU64, kU8 };

// The safetensors name of a dtype ("F32", "F64", "I64", "U64", "U8") and its size in bytes.
const char* dtype_name(DType dtype);
int dtype_size(DType dtype);

struct SafeTensor {
  std::string name;
  DType dtype = DType::kF32;
  std::vector<int64_t> shape;  // [] for a scalar
  std::string bytes;           // little-endian, row-major, product(shape)·dtype_size bytes

  int64_t numel() const;
  // The elements as T; T must match the dtype's size (checked by the caller via dtype).
  template <typename T>
  std::vector<T> values() const;
};

struct SafetensorsFile {
  std::map<std::string, std::string> metadata;
  std::vector<SafeTensor> tensors;  // written in this order

  // Appends a tensor copied from count = product(shape) elements at data.
  void add(const std::string& name, DType dtype, std::vector<int64_t> shape, const void* data);
  void add_f32(const std::string& name, std::vector<int64_t> shape, const float* data);
  void add_f64(const std::string& name, std::vector<int64_t> shape, const double* data);
  void add_i64(const std::string& name, std::vector<int64_t> shape, const int64_t* data);
  void add_u64(const std::string& name, std::vector<int64_t> shape, const uint64_t* data);
  // The tensor of that name, or nullptr.
  const SafeTensor* find(const std::string& name) const;
};

// The file's bytes. The header is padded with spaces to a multiple of 8 bytes.
std::string encode_safetensors(const SafetensorsFile& file);
// Parses and validates bytes (header JSON, dtypes, shapes, offsets covering the data exactly).
// InvalidArgument saying what is wrong otherwise.
Result<SafetensorsFile> decode_safetensors(std::string_view bytes);

// Writes the file atomically (phri/file_io.h).
Status write_safetensors(const std::string& path, const SafetensorsFile& file);
// NotFound when the file is missing, IoError when unreadable, InvalidArgument when malformed.
Result<SafetensorsFile> read_safetensors(const std::string& path);

// The model checkpoint of docs/formats.md#model-checkpoint: for rc_s then rc_a, "<rc>.w_in.index"
// (I64 [nnz, 2], sorted row-major), "<rc>.w_in.real|imag" (F32 [nnz]), the same for w_rc,
// "<rc>.b.real|imag" and
// "<rc>.gamma.real|imag" (F32 [N]); then every FCN tensor under its PyTorch name (F32).
// Metadata: format "phri-checkpoint/1" and config, the given JSON as a string.
SafetensorsFile model_checkpoint(PhriModel<float>& model, const nlohmann::json& config);

// The model a checkpoint of model_checkpoint holds, with the config it was written with: the
// shapes, flags and seed come from the config metadata, the reservoirs are drawn again from
// the seed (and must equal the stored ones), every FCN tensor is read from the file.
// InvalidArgument saying what is missing or does not fit.
struct CheckpointModel {
  PhriModel<float> model;
  nlohmann::json config;
};
Result<CheckpointModel> model_from_checkpoint(const SafetensorsFile& file);

}  // namespace phri
