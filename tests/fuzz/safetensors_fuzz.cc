// decode_safetensors on arbitrary bytes: no crash, no undefined behaviour, and what it accepts
// keeps the promise of SafeTensor (bytes = product(shape) · dtype size) and survives a round
// trip through encode_safetensors.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "phri/checkpoint.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  phri::Result<phri::SafetensorsFile> file = phri::decode_safetensors(bytes);
  if (!file.ok()) return 0;
  for (const phri::SafeTensor& t : file->tensors) {
    if (static_cast<uint64_t>(t.numel()) * phri::dtype_size(t.dtype) != t.bytes.size()) {
      std::abort();
    }
  }
  phri::Result<phri::SafetensorsFile> again =
      phri::decode_safetensors(phri::encode_safetensors(*file));
  if (!again.ok() || again->tensors.size() != file->tensors.size() ||
      again->metadata != file->metadata) {
    std::abort();
  }
  for (size_t i = 0; i < file->tensors.size(); ++i) {
    const phri::SafeTensor& a = file->tensors[i];
    const phri::SafeTensor& b = again->tensors[i];
    if (a.name != b.name || a.dtype != b.dtype || a.shape != b.shape || a.bytes != b.bytes) {
      std::abort();
    }
  }
  return 0;
}
