#include "phri/job_data.h"

#include <fcntl.h>
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <optional>

namespace phri {

struct JobData::File {
  explicit File(int descriptor) : fd(descriptor) {}
  ~File() { ::close(fd); }
  File(const File&) = delete;
  File& operator=(const File&) = delete;
  const int fd;
};

namespace {

constexpr uint64_t kFnvOffset = 1469598103934665603ULL;
constexpr Index kRowsPerWrite = 256;

void mix(uint64_t& h, const void* data, size_t size) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) h = (h ^ p[i]) * 1099511628211ULL;
}

Status check_vector(const VectorD& v, int size, bool positive, const char* name) {
  if (v.size() != size) {
    return Status::InvalidArgument(std::string("normalization ") + name + " has " +
                                   std::to_string(v.size()) + " values, expected " +
                                   std::to_string(size));
  }
  for (Index i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i]) || (positive && !(v[i] > 0))) {
      return Status::InvalidArgument(std::string("normalization ") + name + " has a bad value");
    }
  }
  return Status::Ok();
}

Status write_all(int fd, const float* data, size_t count) {
  const char* p = reinterpret_cast<const char*>(data);
  size_t left = count * sizeof(float);
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      return Status::IoError(std::string("staging the job's data failed: ") + std::strerror(errno));
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
  return Status::Ok();
}

// Rows [r0, r0 + n) of raw, z-scored, into the columns [col, col + raw.cols()) of out.
void zscore_rows(const MatrixD& raw, const VectorD& mean, const VectorD& std, Index r0, Index n,
                 Index col, Index width, float* out) {
  for (Index r = 0; r < n; ++r) {
    float* row = out + r * width + col;
    for (Index k = 0; k < raw.cols(); ++k) {
      row[k] = static_cast<float>((raw(r0 + r, k) - mean[k]) / std[k]);
    }
  }
}

}  // namespace

Status JobData::read(int i, int t0, int count, float* out) const {
  const size_t bytes =
      static_cast<size_t>(count) * static_cast<size_t>(step_width()) * sizeof(float);
  off_t at = static_cast<off_t>((offsets_[i] + static_cast<int64_t>(t0) * step_width()) *
                                static_cast<int64_t>(sizeof(float)));
  char* p = reinterpret_cast<char*>(out);
  size_t left = bytes;
  while (left > 0) {
    const ssize_t n = ::pread(file_->fd, p, left, at);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      return Status::IoError("reading trajectory " + std::to_string(i) +
                             " of the job's data failed: " +
                             (n == 0 ? std::string("the file ends early") : std::strerror(errno)));
    }
    p += n;
    at += n;
    left -= static_cast<size_t>(n);
  }
  return Status::Ok();
}

Result<JobDataWriter> JobDataWriter::create(const std::string& scratch_dir, int obs_dim,
                                            int act_dim, const Normalization& normalization) {
  if (obs_dim < 1 || act_dim < 1) {
    return Status::InvalidArgument("dataset needs obs_dim >= 1 and act_dim >= 1");
  }
  const Normalization& n = normalization;
  for (Status c : {check_vector(n.obs_mean, obs_dim, false, "obs_mean"),
                   check_vector(n.obs_std, obs_dim, true, "obs_std"),
                   check_vector(n.act_mean, act_dim, false, "act_mean"),
                   check_vector(n.act_std, act_dim, true, "act_std")}) {
    if (!c.ok()) return c;
  }
  std::string path = (std::filesystem::path(scratch_dir) / "job-data-XXXXXX").string();
  const int fd = ::mkostemp(path.data(), O_CLOEXEC);
  if (fd < 0) {
    return Status::IoError(path + ": cannot create the job's data file: " + std::strerror(errno));
  }
  ::unlink(path.c_str());  // the open descriptor keeps it until the last reader is done
  JobDataWriter w;
  w.data_.file_ = std::make_shared<const JobData::File>(fd);
  w.data_.obs_dim_ = obs_dim;
  w.data_.act_dim_ = act_dim;
  w.data_.normalization_ = normalization;
  w.data_.fingerprint_ = kFnvOffset;
  return w;
}

Status JobDataWriter::add(size_t index, const Trajectory& t) {
  JobData& d = data_;
  if (t.obs.cols() != d.obs_dim_ || t.act.cols() != d.act_dim_ || t.obs.rows() != t.act.rows()) {
    return Status::InvalidArgument("trajectory " + std::to_string(index) +
                                   " does not have the dataset's shape");
  }
  const Normalization& n = d.normalization_;
  const Index width = d.step_width();
  std::vector<float> rows(static_cast<size_t>(std::min(kRowsPerWrite, t.obs.rows()) * width));
  for (Index r0 = 0; r0 < t.obs.rows(); r0 += kRowsPerWrite) {
    const Index count = std::min(kRowsPerWrite, t.obs.rows() - r0);
    zscore_rows(t.obs, n.obs_mean, n.obs_std, r0, count, 0, width, rows.data());
    zscore_rows(t.act, n.act_mean, n.act_std, r0, count, d.obs_dim_, width, rows.data());
    Status s = write_all(d.file_->fd, rows.data(), static_cast<size_t>(count * width));
    if (!s.ok()) return s;
  }
  mix(d.fingerprint_, t.split.data(), t.split.size());
  mix(d.fingerprint_, t.obs.data(), sizeof(double) * static_cast<size_t>(t.obs.size()));
  mix(d.fingerprint_, t.act.data(), sizeof(double) * static_cast<size_t>(t.act.size()));
  d.offsets_.push_back(written_);
  d.trajectories_.push_back({t.split, t.labels, static_cast<int>(t.obs.rows())});
  written_ += static_cast<int64_t>(t.obs.rows()) * width;
  return Status::Ok();
}

Result<JobData> JobDataWriter::finish() {
  const Normalization& n = data_.normalization_;
  for (const VectorD* v : {&n.obs_mean, &n.obs_std, &n.act_mean, &n.act_std}) {
    mix(data_.fingerprint_, v->data(), sizeof(double) * static_cast<size_t>(v->size()));
  }
  return data_;
}

Result<JobData> stage_dataset(const Dataset& dataset, const std::string& scratch_dir) {
  Result<JobDataWriter> w =
      JobDataWriter::create(scratch_dir, dataset.obs_dim, dataset.act_dim, dataset.normalization);
  if (!w.ok()) return w.status();
  for (size_t i = 0; i < dataset.trajectories.size(); ++i) {
    Status s = w->add(i, dataset.trajectories[i]);
    if (!s.ok()) return s;
  }
  return w->finish();
}

Result<JobData> stage_dataset_folder(const std::string& dir, const std::string& scratch_dir) {
  std::optional<JobDataWriter> w;
  Result<Dataset> header =
      read_dataset_streamed(dir, [&](const Dataset& h, size_t i, const Trajectory& t) {
        if (!w) {
          Result<JobDataWriter> made =
              JobDataWriter::create(scratch_dir, h.obs_dim, h.act_dim, h.normalization);
          if (!made.ok()) return made.status();
          w.emplace(std::move(*made));
        }
        return w->add(i, t);
      });
  if (!header.ok()) return header.status();
  return w->finish();  // a read dataset has at least one trajectory
}

std::vector<int> split_indices(const JobData& data, const std::string& split) {
  std::vector<int> out;
  for (size_t i = 0; i < data.trajectories().size(); ++i) {
    if (data.trajectories()[i].split == split) out.push_back(static_cast<int>(i));
  }
  return out;
}

Result<std::string> temp_folder() {
  std::error_code ec;
  const std::filesystem::path dir = std::filesystem::temp_directory_path(ec);
  if (ec) return Status::IoError("no folder for temporary files: " + ec.message());
  return dir.string();
}

}  // namespace phri
