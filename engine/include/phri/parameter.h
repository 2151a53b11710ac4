// A view of one trainable parameter tensor and its gradient, for the optimizer and for
// checkpoints. Names and shapes follow PyTorch (e.g. "enc_s.0.weight" [out, in]); values and
// gradients are contiguous, row-major, owned by the module that handed out the view.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "phri/tensor.h"

namespace phri {

template <typename T>
struct ParameterRef {
  std::string name;            // PyTorch state_dict key
  T* value = nullptr;          // size elements, row-major in shape
  T* grad = nullptr;           // size elements, same layout as value
  Index size = 0;              // product of shape
  std::vector<int64_t> shape;  // PyTorch shape, e.g. {out, in} or {out}
};

// Sets every gradient of the list to zero.
template <typename T>
void zero_grad(const std::vector<ParameterRef<T>>& params);

// Total element count of the list.
template <typename T>
Index parameter_count(const std::vector<ParameterRef<T>>& params);

}  // namespace phri
