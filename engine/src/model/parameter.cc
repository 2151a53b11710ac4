#include "phri/parameter.h"

#include <algorithm>

namespace phri {

template <typename T>
void zero_grad(const std::vector<ParameterRef<T>>& params) {
  for (const auto& p : params) std::fill(p.grad, p.grad + p.size, T(0));
}

template <typename T>
Index parameter_count(const std::vector<ParameterRef<T>>& params) {
  Index n = 0;
  for (const auto& p : params) n += p.size;
  return n;
}

template void zero_grad<float>(const std::vector<ParameterRef<float>>&);
template void zero_grad<double>(const std::vector<ParameterRef<double>>&);
template Index parameter_count<float>(const std::vector<ParameterRef<float>>&);
template Index parameter_count<double>(const std::vector<ParameterRef<double>>&);

}  // namespace phri
