// Dataset folder format (docs/formats.md#dataset-folder): reading with validation, writing,
// normalization.
#include "phri/dataset.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <string_view>

#include "phri/file_io.h"

namespace phri {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kManifest = "manifest.json";

std::string in_quotes(std::string_view s) {
  std::string out = "'";
  for (char c : s) {
    if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned char>(c));
      out += buf;
    } else {
      out += c;
    }
  }
  if (out.size() > 41) out = out.substr(0, 38) + "...";
  return out + "'";
}

Status invalid(const std::string& where, const std::string& what) {
  return Status::InvalidArgument(where + ": " + what);
}

// --- manifest -------------------------------------------------------------------------------

Result<std::string> read_text(const fs::path& path, const std::string& name) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(path, ec);
  if (!fs::exists(st)) return Status::NotFound(name + ": file not found");
  // A link could point outside the folder (archives can carry them): regular files only.
  if (fs::is_symlink(st)) return Status::InvalidArgument(name + ": is a symbolic link");
  if (!fs::is_regular_file(st)) return Status::InvalidArgument(name + ": not a regular file");
  return read_file(path.string(), name);
}

Status check_keys(const json& obj, const std::set<std::string>& allowed, const std::string& where) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    if (!allowed.count(it.key())) return invalid(where, "unknown key " + in_quotes(it.key()));
  }
  return Status::Ok();
}

Result<int> positive_dim(const json& m, const char* key) {
  const std::string where = std::string(kManifest) + ": " + key;
  if (!m.contains(key)) return Status::InvalidArgument(where + " is missing");
  const json& v = m[key];
  if (!v.is_number_integer()) return Status::InvalidArgument(where + " must be an integer");
  const int64_t n = v.get<int64_t>();
  if (n < 1 || n > 1000000) {
    return Status::InvalidArgument(where + " must be in [1, 1000000], got " + std::to_string(n));
  }
  return static_cast<int>(n);
}

// A file name must name a file directly inside the dataset folder.
Status check_file_name(const std::string& name, const std::string& where) {
  if (name.empty()) return invalid(where, "file name is empty");
  if (name.find('/') != std::string::npos || name.find('\\') != std::string::npos) {
    return invalid(where, "file name " + in_quotes(name) + " contains a path separator");
  }
  if (name.find("..") != std::string::npos) {
    return invalid(where, "file name " + in_quotes(name) + " contains '..'");
  }
  if (name == "." || name == kManifest) {
    return invalid(where, "file name " + in_quotes(name) + " is reserved");
  }
  for (char c : name) {
    if (static_cast<unsigned char>(c) < 0x20) {
      return invalid(where, "file name " + in_quotes(name) + " contains a control character");
    }
  }
  return Status::Ok();
}

Result<VectorD> number_array(const json& obj, const char* key, int expected, bool positive) {
  const std::string where = std::string(kManifest) + ": normalization." + key;
  if (!obj.contains(key)) return Status::InvalidArgument(where + " is missing");
  const json& arr = obj[key];
  if (!arr.is_array()) return Status::InvalidArgument(where + " must be an array of numbers");
  if (static_cast<int>(arr.size()) != expected) {
    return Status::InvalidArgument(where + " has " + std::to_string(arr.size()) +
                                   " values, expected " + std::to_string(expected));
  }
  VectorD out(expected);
  for (int i = 0; i < expected; ++i) {
    const json& v = arr[i];
    const std::string at = where + "[" + std::to_string(i) + "]";
    if (!v.is_number()) return Status::InvalidArgument(at + " is not a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) return Status::InvalidArgument(at + " is not finite");
    if (positive && !(x > 0.0)) {
      return Status::InvalidArgument(at + " must be positive, got " + v.dump());
    }
    out[i] = x;
  }
  return out;
}

Result<Normalization> parse_normalization(const json& n, int obs_dim, int act_dim) {
  const std::string where = std::string(kManifest) + ": normalization";
  if (!n.is_object()) return Status::InvalidArgument(where + " must be an object");
  if (Status s = check_keys(n, {"obs_mean", "obs_std", "act_mean", "act_std"}, where); !s.ok()) {
    return s;
  }
  Normalization out;
  auto om = number_array(n, "obs_mean", obs_dim, false);
  if (!om.ok()) return om.status();
  auto os = number_array(n, "obs_std", obs_dim, true);
  if (!os.ok()) return os.status();
  auto am = number_array(n, "act_mean", act_dim, false);
  if (!am.ok()) return am.status();
  auto as = number_array(n, "act_std", act_dim, true);
  if (!as.ok()) return as.status();
  out.obs_mean = std::move(*om);
  out.obs_std = std::move(*os);
  out.act_mean = std::move(*am);
  out.act_std = std::move(*as);
  return out;
}

Status parse_entry(const json& e, size_t index, std::set<std::string>* seen, Trajectory* out) {
  const std::string where =
      std::string(kManifest) + ": trajectories[" + std::to_string(index) + "]";
  if (!e.is_object()) return invalid(where, "must be an object");
  if (Status s = check_keys(e, {"file", "split", "labels"}, where); !s.ok()) return s;
  if (!e.contains("file") || !e["file"].is_string()) return invalid(where, "file must be a string");
  out->file = e["file"].get<std::string>();
  if (Status s = check_file_name(out->file, where); !s.ok()) return s;
  if (!seen->insert(out->file).second) {
    return invalid(where, "file " + in_quotes(out->file) + " is listed twice");
  }
  if (!e.contains("split")) return invalid(where + " (" + out->file + ")", "split is missing");
  if (!e["split"].is_string()) {
    return invalid(where + " (" + out->file + ")", "split must be \"train\", \"val\" or \"test\"");
  }
  out->split = e["split"].get<std::string>();
  if (out->split != "train" && out->split != "val" && out->split != "test") {
    return invalid(where + " (" + out->file + ")",
                   "split " + in_quotes(out->split) + " is not one of train, val, test");
  }
  if (e.contains("labels")) {
    const json& labels = e["labels"];
    if (!labels.is_object()) {
      return invalid(where + " (" + out->file + ")", "labels must be an object of strings");
    }
    for (auto it = labels.begin(); it != labels.end(); ++it) {
      if (!it.value().is_string()) {
        return invalid(
            where + " (" + out->file + ")",
            "label " + in_quotes(it.key()) + " must be a string, got " + it.value().dump());
      }
      out->labels[it.key()] = it.value().get<std::string>();
    }
  }
  return Status::Ok();
}

// --- CSV --------------------------------------------------------------------------------------

std::vector<std::string> column_names(int obs_dim, int act_dim) {
  std::vector<std::string> names;
  names.reserve(obs_dim + act_dim);
  for (int i = 0; i < obs_dim; ++i) names.push_back("o" + std::to_string(i));
  for (int i = 0; i < act_dim; ++i) names.push_back("a" + std::to_string(i));
  return names;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

void split_fields(std::string_view line, std::vector<std::string_view>* fields) {
  fields->clear();
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      fields->push_back(trim(line.substr(start)));
      return;
    }
    fields->push_back(trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

Status check_header(const std::vector<std::string_view>& got,
                    const std::vector<std::string>& expected, const std::string& file) {
  const std::string where = file + ": row 1 (header)";
  for (size_t i = 0; i < std::max(got.size(), expected.size()); ++i) {
    if (i >= got.size()) return invalid(where, "missing column " + in_quotes(expected[i]));
    if (i >= expected.size()) return invalid(where, "extra column " + in_quotes(got[i]));
    if (got[i] == expected[i]) continue;
    const std::string pos = "position " + std::to_string(i + 1);
    for (const auto& name : expected) {
      if (got[i] == name) {
        return invalid(where, "column " + in_quotes(got[i]) + " is out of order at " + pos +
                                  ", expected " + in_quotes(expected[i]));
      }
    }
    return invalid(where, "unexpected column " + in_quotes(got[i]) + " at " + pos + ", expected " +
                              in_quotes(expected[i]));
  }
  return Status::Ok();
}

// Empty when s is a complete decimal number, else why not.
std::string parse_double(std::string_view s, double* out) {
  const std::string_view text = s;
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return in_quotes(text) + " is not a number";
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  if (ptr != s.data() + s.size()) return in_quotes(text) + " is not a number";
  if (ec == std::errc::result_out_of_range) return in_quotes(text) + " is out of range";
  if (ec != std::errc()) return in_quotes(text) + " is not a number";
  return {};
}

Status parse_csv(std::string_view text, int obs_dim, int act_dim, Trajectory* traj) {
  const std::string& file = traj->file;
  if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  const std::vector<std::string> names = column_names(obs_dim, act_dim);
  const size_t width = names.size();

  // Lines, with trailing empty lines dropped (a final newline is normal).
  std::vector<std::string_view> lines;
  size_t start = 0;
  while (start <= text.size()) {
    size_t nl = text.find('\n', start);
    if (nl == std::string_view::npos) nl = text.size();
    lines.push_back(text.substr(start, nl - start));
    start = nl + 1;
  }
  while (!lines.empty() && trim(lines.back()).empty()) lines.pop_back();
  if (lines.empty()) return invalid(file, "empty file, expected a header row");

  std::vector<std::string_view> fields;
  split_fields(lines[0], &fields);
  if (Status s = check_header(fields, names, file); !s.ok()) return s;

  const size_t steps = lines.size() - 1;
  if (steps < 2) {
    return invalid(file, std::to_string(steps) + " step(s), a trajectory needs at least 2");
  }
  traj->obs.resize(static_cast<Index>(steps), obs_dim);
  traj->act.resize(static_cast<Index>(steps), act_dim);
  for (size_t r = 0; r < steps; ++r) {
    const std::string row = file + ": row " + std::to_string(r + 2);
    if (trim(lines[r + 1]).empty()) return invalid(row, "empty line");
    split_fields(lines[r + 1], &fields);
    if (fields.size() != width) {
      return invalid(row,
                     std::to_string(fields.size()) + " fields, expected " + std::to_string(width));
    }
    for (size_t c = 0; c < width; ++c) {
      double x;
      if (std::string why = parse_double(fields[c], &x); !why.empty()) {
        return invalid(row + ", column " + names[c], why);
      }
      if (!std::isfinite(x)) {
        return invalid(row + ", column " + names[c], in_quotes(fields[c]) + " is not finite");
      }
      if (static_cast<int>(c) < obs_dim) {
        traj->obs(static_cast<Index>(r), static_cast<Index>(c)) = x;
      } else {
        traj->act(static_cast<Index>(r), static_cast<Index>(c) - obs_dim) = x;
      }
    }
  }
  return Status::Ok();
}

void append_number(double x, std::string* out) {
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, x);  // shortest round-trip
  out->append(buf, ec == std::errc() ? ptr : buf);
}

json vector_json(const VectorD& v) {
  json arr = json::array();
  for (Index i = 0; i < v.size(); ++i) arr.push_back(v[i]);
  return arr;
}

Status check_normalization_sizes(const Normalization& n, int obs_dim, int act_dim) {
  if (n.obs_mean.size() != obs_dim || n.obs_std.size() != obs_dim || n.act_mean.size() != act_dim ||
      n.act_std.size() != act_dim) {
    return Status::InvalidArgument("normalization lengths do not match obs_dim/act_dim");
  }
  return Status::Ok();
}

}  // namespace

std::string trajectory_csv(const Trajectory& trajectory) {
  const Index obs_dim = trajectory.obs.cols(), act_dim = trajectory.act.cols();
  const std::vector<std::string> names =
      column_names(static_cast<int>(obs_dim), static_cast<int>(act_dim));
  std::string out;
  out.reserve(static_cast<size_t>(trajectory.obs.rows() * (obs_dim + act_dim) * 12 + 64));
  for (size_t i = 0; i < names.size(); ++i) {
    if (i) out += ',';
    out += names[i];
  }
  out += '\n';
  for (Index r = 0; r < trajectory.obs.rows(); ++r) {
    for (Index c = 0; c < obs_dim; ++c) {
      if (c) out += ',';
      append_number(trajectory.obs(r, c), &out);
    }
    for (Index c = 0; c < act_dim; ++c) {
      out += ',';
      append_number(trajectory.act(r, c), &out);
    }
    out += '\n';
  }
  return out;
}

namespace {

// Hands each training trajectory, in dataset order, to a callback.
using TrainVisitor = std::function<Status(const std::function<void(const Trajectory&)>&)>;

// Z-score statistics from two visits of the training trajectories: the column sums, then the
// sums of squared deviations from the mean (for accuracy).
Result<Normalization> normalization_of(int obs_dim, int act_dim, const TrainVisitor& visit) {
  Normalization n;
  n.obs_mean.setZero(obs_dim);
  n.obs_std.setZero(obs_dim);
  n.act_mean.setZero(act_dim);
  n.act_std.setZero(act_dim);
  double count = 0;
  Status s = visit([&](const Trajectory& t) {
    n.obs_mean += t.obs.colwise().sum().transpose();
    n.act_mean += t.act.colwise().sum().transpose();
    count += static_cast<double>(t.obs.rows());
  });
  if (!s.ok()) return s;
  if (count == 0) return Status::InvalidArgument("dataset has no training trajectory");
  n.obs_mean /= count;
  n.act_mean /= count;
  auto deviations = [](const MatrixD& x, const VectorD& mean) -> VectorD {
    return (x.rowwise() - mean.transpose()).array().square().colwise().sum().matrix().transpose();
  };
  s = visit([&](const Trajectory& t) {
    n.obs_std += deviations(t.obs, n.obs_mean);
    n.act_std += deviations(t.act, n.act_mean);
  });
  if (!s.ok()) return s;
  for (VectorD* sd : {&n.obs_std, &n.act_std}) {
    for (Index k = 0; k < sd->size(); ++k) {
      // Scalar sqrt: Eigen's AVX-512 packet sqrt trips GCC 12's -Wmaybe-uninitialized.
      const double v = std::sqrt((*sd)[k] / count);
      (*sd)[k] = v >= 1e-12 ? v : 1.0;
    }
  }
  return n;
}

// The manifest's fields and every trajectory's entry (values left empty).
Status read_manifest(const std::string& dir, Dataset* out, bool* has_normalization) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return Status::NotFound(dir + ": not a directory");
  const fs::path root(dir);
  auto text = read_text(root / kManifest, kManifest);
  if (!text.ok()) return text.status();

  json m;
  try {
    m = json::parse(*text);
  } catch (const json::parse_error& e) {
    return Status::InvalidArgument(std::string(kManifest) + ": not valid JSON (byte " +
                                   std::to_string(e.byte) + ")");
  } catch (const json::out_of_range&) {  // a number beyond double, such as 1e999
    return Status::InvalidArgument(std::string(kManifest) + ": a number is out of range");
  }
  if (!m.is_object()) return Status::InvalidArgument(std::string(kManifest) + ": not an object");
  if (Status s = check_keys(
          m, {"name", "dt", "obs_dim", "act_dim", "trajectories", "normalization"}, kManifest);
      !s.ok()) {
    return s;
  }

  Dataset& ds = *out;
  if (!m.contains("name") || !m["name"].is_string()) {
    return Status::InvalidArgument(std::string(kManifest) + ": name must be a string");
  }
  ds.name = m["name"].get<std::string>();
  if (!m.contains("dt") || !m["dt"].is_number()) {
    return Status::InvalidArgument(std::string(kManifest) + ": dt must be a number");
  }
  ds.dt = m["dt"].get<double>();
  if (!std::isfinite(ds.dt) || !(ds.dt > 0)) {
    return Status::InvalidArgument(std::string(kManifest) + ": dt must be positive and finite");
  }
  auto obs_dim = positive_dim(m, "obs_dim");
  if (!obs_dim.ok()) return obs_dim.status();
  auto act_dim = positive_dim(m, "act_dim");
  if (!act_dim.ok()) return act_dim.status();
  ds.obs_dim = *obs_dim;
  ds.act_dim = *act_dim;

  if (!m.contains("trajectories") || !m["trajectories"].is_array()) {
    return Status::InvalidArgument(std::string(kManifest) + ": trajectories must be an array");
  }
  const json& entries = m["trajectories"];
  if (entries.empty()) return Status::InvalidArgument(std::string(kManifest) + ": no trajectories");
  std::set<std::string> seen;
  ds.trajectories.resize(entries.size());
  for (size_t i = 0; i < entries.size(); ++i) {
    if (Status s = parse_entry(entries[i], i, &seen, &ds.trajectories[i]); !s.ok()) return s;
  }
  if (split_indices(ds, "train").empty()) {
    return Status::InvalidArgument(std::string(kManifest) +
                                   ": no trajectory has split \"train\" (at least one is needed)");
  }
  *has_normalization = m.contains("normalization");
  if (*has_normalization) {
    auto n = parse_normalization(m["normalization"], ds.obs_dim, ds.act_dim);
    if (!n.ok()) return n.status();
    ds.normalization = std::move(*n);
  }
  return Status::Ok();
}

// The values of one trajectory listed in the manifest, from its CSV file.
Status read_values(const fs::path& root, const Dataset& ds, Trajectory* t) {
  auto csv = read_text(root / t->file, t->file);
  if (!csv.ok()) {
    if (csv.status().code() != Status::Code::kNotFound) return csv.status();
    return Status::NotFound(t->file + ": file listed in manifest.json not found");
  }
  return parse_csv(*csv, ds.obs_dim, ds.act_dim, t);
}

}  // namespace

Result<Normalization> compute_normalization(const Dataset& dataset) {
  const std::vector<int> train = split_indices(dataset, "train");
  if (train.empty()) return Status::InvalidArgument("dataset has no training trajectory");
  return normalization_of(dataset.obs_dim, dataset.act_dim,
                          [&](const std::function<void(const Trajectory&)>& f) {
                            for (int i : train) f(dataset.trajectories[i]);
                            return Status::Ok();
                          });
}

Result<Dataset> read_dataset(const std::string& dir) {
  Dataset ds;
  bool has_normalization = false;
  if (Status s = read_manifest(dir, &ds, &has_normalization); !s.ok()) return s;
  const fs::path root(dir);
  for (Trajectory& t : ds.trajectories) {
    if (Status s = read_values(root, ds, &t); !s.ok()) return s;
  }
  if (!has_normalization) {
    auto n = compute_normalization(ds);
    if (!n.ok()) return n.status();
    ds.normalization = std::move(*n);
  }
  return ds;
}

Result<Dataset> read_dataset_streamed(const std::string& dir, const TrajectorySink& sink,
                                      MissingNormalization missing) {
  Dataset ds;
  bool has_normalization = false;
  if (Status s = read_manifest(dir, &ds, &has_normalization); !s.ok()) return s;
  const fs::path root(dir);
  if (!has_normalization && missing == MissingNormalization::kCompute) {
    const std::vector<int> train = split_indices(ds, "train");
    auto n = normalization_of(ds.obs_dim, ds.act_dim,
                              [&](const std::function<void(const Trajectory&)>& f) {
                                for (int i : train) {
                                  Trajectory t = ds.trajectories[i];
                                  if (Status s = read_values(root, ds, &t); !s.ok()) return s;
                                  f(t);
                                }
                                return Status::Ok();
                              });
    if (!n.ok()) return n.status();
    ds.normalization = std::move(*n);
  }
  for (size_t i = 0; i < ds.trajectories.size(); ++i) {
    Trajectory t = ds.trajectories[i];
    if (Status s = read_values(root, ds, &t); !s.ok()) return s;
    if (Status s = sink(ds, i, t); !s.ok()) return s;
  }
  return ds;
}

Result<Trajectory> read_trajectory(const std::string& dir, const Dataset& header, size_t index) {
  if (index >= header.trajectories.size()) {
    return Status::InvalidArgument("the dataset has no trajectory " + std::to_string(index));
  }
  Trajectory t = header.trajectories[index];
  if (Status s = read_values(fs::path(dir), header, &t); !s.ok()) return s;
  return t;
}

Status write_dataset(const Dataset& dataset, const std::string& dir) {
  if (dataset.obs_dim < 1 || dataset.act_dim < 1) {
    return Status::InvalidArgument("obs_dim and act_dim must be at least 1");
  }
  if (!std::isfinite(dataset.dt) || !(dataset.dt > 0)) {
    return Status::InvalidArgument("dt must be positive and finite");
  }
  Normalization norm = dataset.normalization;
  if (norm.obs_mean.size() == 0 && norm.obs_std.size() == 0 && norm.act_mean.size() == 0 &&
      norm.act_std.size() == 0) {
    auto n = compute_normalization(dataset);
    if (!n.ok()) return n.status();
    norm = std::move(*n);
  }
  if (Status s = check_normalization_sizes(norm, dataset.obs_dim, dataset.act_dim); !s.ok()) {
    return s;
  }

  std::set<std::string> seen;
  json entries = json::array();
  for (size_t i = 0; i < dataset.trajectories.size(); ++i) {
    const Trajectory& t = dataset.trajectories[i];
    const std::string where = "trajectory " + std::to_string(i);
    if (Status s = check_file_name(t.file, where); !s.ok()) return s;
    if (!seen.insert(t.file).second)
      return invalid(where, "file " + in_quotes(t.file) + " repeated");
    if (t.split != "train" && t.split != "val" && t.split != "test") {
      return invalid(where, "split " + in_quotes(t.split) + " is not one of train, val, test");
    }
    if (t.obs.cols() != dataset.obs_dim || t.act.cols() != dataset.act_dim ||
        t.obs.rows() != t.act.rows() || t.obs.rows() < 2) {
      return invalid(where, "shape does not match obs_dim/act_dim or has fewer than 2 steps");
    }
    if (!t.obs.allFinite() || !t.act.allFinite()) return invalid(where, "non-finite value");
    json labels = json::object();
    for (const auto& [k, v] : t.labels) labels[k] = v;
    entries.push_back({{"file", t.file}, {"split", t.split}, {"labels", labels}});
  }

  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Status::IoError(dir + ": cannot create directory: " + ec.message());
  const fs::path root(dir);
  for (const Trajectory& t : dataset.trajectories) {
    if (Status s = write_file_atomic((root / t.file).string(), trajectory_csv(t)); !s.ok())
      return s;
  }
  json m = {{"name", dataset.name},
            {"dt", dataset.dt},
            {"obs_dim", dataset.obs_dim},
            {"act_dim", dataset.act_dim},
            {"trajectories", entries},
            {"normalization",
             {{"obs_mean", vector_json(norm.obs_mean)},
              {"obs_std", vector_json(norm.obs_std)},
              {"act_mean", vector_json(norm.act_mean)},
              {"act_std", vector_json(norm.act_std)}}}};
  return write_file_atomic((root / kManifest).string(), m.dump(1) + "\n");
}

std::vector<int> split_indices(const Dataset& dataset, const std::string& split) {
  std::vector<int> out;
  for (size_t i = 0; i < dataset.trajectories.size(); ++i) {
    if (dataset.trajectories[i].split == split) out.push_back(static_cast<int>(i));
  }
  return out;
}

}  // namespace phri
