#include "phri/matmul.h"

#include <oneapi/dnnl/dnnl.hpp>

#include <string>

#if DNNL_CPU_RUNTIME == DNNL_RUNTIME_OMP
// oneDNN runs its primitives on OpenMP here: each calling thread asks for a team of one.
extern "C" void omp_set_num_threads(int);
#endif

namespace phri {
namespace {

// Every engine thread that calls oneDNN runs its product alone: the job's parallelism comes
// from its own threads, so two jobs on two cores never start more threads than cores.
void run_single_threaded() {
#if DNNL_CPU_RUNTIME == DNNL_RUNTIME_OMP
  thread_local bool pinned = false;
  if (!pinned) {
    omp_set_num_threads(1);
    pinned = true;
  }
#endif
}

// The CPU engine, made once (immutable, shared by every plan).
const dnnl::engine& cpu_engine() {
  static const dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  return engine;
}

dnnl::memory::desc desc_of(Index rows, Index cols, Index row_stride, Index col_stride) {
  return dnnl::memory::desc({rows, cols}, dnnl::memory::data_type::f32, {row_stride, col_stride});
}

// What a primitive was built for: shapes, strides and the kind of write.
struct Key {
  Index m = 0, k = 0, n = 0;
  Index a_rs = 0, a_cs = 0, b_rs = 0, b_cs = 0, ldc = 0;
  bool accumulate = false, bias = false;

  bool operator==(const Key& o) const {
    return m == o.m && k == o.k && n == o.n && a_rs == o.a_rs && a_cs == o.a_cs && b_rs == o.b_rs &&
           b_cs == o.b_cs && ldc == o.ldc && accumulate == o.accumulate && bias == o.bias;
  }
};

// Strides of a dimension of extent 1 do not matter to the product: fixed so that equal
// products share a plan and oneDNN sees a dense layout.
Index canonical(Index extent, Index stride, Index dense) {
  return extent == 1 ? dense : stride;
}

Key key_of(const MatrixView& a, const MatrixView& b, Index ldc, bool accumulate, bool bias) {
  Key key;
  key.m = a.rows;
  key.k = a.cols;
  key.n = b.cols;
  key.a_rs = canonical(a.rows, a.row_stride, a.cols * a.col_stride);
  key.a_cs = canonical(a.cols, a.col_stride, 1);
  key.b_rs = canonical(b.rows, b.row_stride, b.cols * b.col_stride);
  key.b_cs = canonical(b.cols, b.col_stride, 1);
  key.ldc = canonical(a.rows, ldc, b.cols);
  key.accumulate = accumulate;
  key.bias = bias;
  return key;
}

}  // namespace

struct Matmul::Plan {
  explicit Plan(const Key& k) : key(k), stream(cpu_engine()) {
    const dnnl::engine& engine = cpu_engine();
    const dnnl::memory::desc a = desc_of(k.m, k.k, k.a_rs, k.a_cs);
    const dnnl::memory::desc b = desc_of(k.k, k.n, k.b_rs, k.b_cs);
    const dnnl::memory::desc c = desc_of(k.m, k.n, k.ldc, 1);
    const dnnl::memory::desc bias = desc_of(1, k.n, k.n, 1);
    dnnl::primitive_attr attr;
    attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
    if (k.accumulate) {
      dnnl::post_ops ops;
      ops.append_sum(1.0f);
      attr.set_post_ops(ops);
    }
    const dnnl::matmul::desc desc =
        k.bias ? dnnl::matmul::desc(a, b, bias, c) : dnnl::matmul::desc(a, b, c);
    const dnnl::matmul::primitive_desc pd(desc, attr, engine);
    primitive = dnnl::matmul(pd);
    src = dnnl::memory(a, engine, DNNL_MEMORY_NONE);
    weights = dnnl::memory(b, engine, DNNL_MEMORY_NONE);
    dst = dnnl::memory(c, engine, DNNL_MEMORY_NONE);
    if (k.bias) bias_memory = dnnl::memory(bias, engine, DNNL_MEMORY_NONE);
    scratchpad = dnnl::memory(pd.scratchpad_desc(), engine);
  }

  void run(const float* a, const float* b, float* c, const float* bias) {
    src.set_data_handle(const_cast<float*>(a));
    weights.set_data_handle(const_cast<float*>(b));
    dst.set_data_handle(c);
    dnnl_exec_arg_t args[5] = {{DNNL_ARG_SRC, src.get()},
                               {DNNL_ARG_WEIGHTS, weights.get()},
                               {DNNL_ARG_DST, dst.get()},
                               {DNNL_ARG_SCRATCHPAD, scratchpad.get()},
                               {DNNL_ARG_BIAS, nullptr}};
    int count = 4;
    if (bias != nullptr) {
      bias_memory.set_data_handle(const_cast<float*>(bias));
      args[4].memory = bias_memory.get();
      count = 5;
    }
    dnnl::error::wrap_c_api(dnnl_primitive_execute(primitive.get(), stream.get(), count, args),
                            "could not run a matmul primitive");
  }

  Key key;
  dnnl::stream stream;
  dnnl::matmul primitive;
  dnnl::memory src, weights, dst, bias_memory, scratchpad;
};

Matmul::Matmul() = default;
Matmul::~Matmul() = default;
Matmul::Matmul(const Matmul&) {}
Matmul& Matmul::operator=(const Matmul& other) {
  if (this != &other) {
    plans_.clear();
    row_.clear();
  }
  return *this;
}
Matmul::Matmul(Matmul&&) noexcept = default;
Matmul& Matmul::operator=(Matmul&&) noexcept = default;

size_t Matmul::cached() const {
  return plans_.size();
}

void Matmul::compute(const MatrixView& a, const MatrixView& b, float* c, Index ldc, bool accumulate,
                     const float* bias) {
  eigen_assert(a.cols == b.rows);
  eigen_assert(!(accumulate && bias != nullptr));
  const Index m = a.rows, n = b.cols;
  if (m == 0 || n == 0) return;
  if (a.cols == 0) {  // an empty sum: c stays, or becomes the bias (or zero)
    if (accumulate) return;
    for (Index i = 0; i < m; ++i) {
      for (Index j = 0; j < n; ++j) c[i * ldc + j] = bias != nullptr ? bias[j] : 0.0f;
    }
    return;
  }
  run_single_threaded();
  // A single strided row (a one-trajectory batch read from a neuron-major plane) is made
  // dense first, so that it takes the same kernel, and gives the same bits, as a dense row.
  MatrixView dense_a = a;
  if (a.rows == 1 && a.col_stride != 1) {
    if (static_cast<Index>(row_.size()) < a.cols) row_.resize(static_cast<size_t>(a.cols));
    for (Index j = 0; j < a.cols; ++j) row_[static_cast<size_t>(j)] = a.data[j * a.col_stride];
    dense_a = {row_.data(), 1, a.cols, a.cols, 1};
  }
  const Key key = key_of(dense_a, b, ldc, accumulate, bias != nullptr);
  for (const std::unique_ptr<Plan>& plan : plans_) {
    if (plan->key == key) {
      plan->run(dense_a.data, b.data, c, bias);
      return;
    }
  }
  plans_.push_back(std::make_unique<Plan>(key));
  plans_.back()->run(dense_a.data, b.data, c, bias);
}

std::string matmul_implementation(Index m, Index k, Index n) {
  const dnnl::matmul::desc desc(desc_of(m, k, k, 1), desc_of(k, n, n, 1), desc_of(m, n, n, 1));
  const dnnl::matmul::primitive_desc pd(desc, cpu_engine());
  return pd.impl_info_str();
}

}  // namespace phri
