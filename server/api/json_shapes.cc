#include "api/json_shapes.h"

#include <cmath>
#include <cstdio>
#include <ctime>

#include "jobs/provenance.h"

namespace phri::server {

using nlohmann::json;

json iso_time(const std::optional<double>& unix_seconds) {
  if (!unix_seconds) return nullptr;
  const double t = *unix_seconds;
  const std::time_t whole = static_cast<std::time_t>(std::floor(t));
  int millis = static_cast<int>(std::lround((t - static_cast<double>(whole)) * 1000.0));
  if (millis > 999) millis = 999;
  std::tm tm{};
  gmtime_r(&whole, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, millis);
  return std::string(buf);
}

namespace {

// What made a simulated dataset; one simulated before the stance was a parameter stood off to
// the side of its active hand, the `arm` stance.
json simulator_of(const DatasetRecord& d) {
  if (d.source != "simulator") return nullptr;
  json params = d.params;
  if (params.is_object() && !params.contains("stance")) params["stance"] = "arm";
  return params;
}

}  // namespace

json to_json(const SimulationOptions& o) {
  return {{"seed", o.seed},
          {"per_condition", {o.train, o.val, o.test}},
          {"steps", o.steps},
          {"stance", stance_name(o.stance)}};
}

json to_json(const DatasetRecord& d) {
  return {{"id", d.id},           {"name", d.name},
          {"source", d.source},   {"simulator", simulator_of(d)},
          {"dt", d.dt},           {"obs_dim", d.obs_dim},
          {"act_dim", d.act_dim}, {"trajectories", d.trajectories},
          {"splits", d.splits},   {"created_at", iso_time(d.created_at)}};
}

json to_json(const JobCounts& c) {
  return {{"queued", c.queued}, {"running", c.running},     {"succeeded", c.succeeded},
          {"failed", c.failed}, {"cancelled", c.cancelled}, {"total", c.total()}};
}

std::optional<double> eta_seconds(const SweepRecord& w, double now) {
  const double total = static_cast<double>(w.counts.total());
  const double remaining = std::max(0.0, total - w.work_done);
  if (w.counts.queued + w.counts.running == 0) return 0.0;
  if (!w.started_at || w.trained_work <= 0) return std::nullopt;
  const double elapsed = now - *w.started_at;
  if (elapsed <= 0) return std::nullopt;
  return remaining * elapsed / w.trained_work;
}

json to_json(const SweepRecord& w, double now, const std::vector<int64_t>* jobs) {
  const double total = static_cast<double>(w.counts.total());
  const std::optional<double> eta = eta_seconds(w, now);
  json out = {{"id", w.id},
              {"name", w.name},
              {"dataset_id", w.dataset_id},
              {"preset", w.preset},
              {"config", w.config},
              {"overrides", w.overrides},
              {"conditions", w.conditions},
              {"seeds", w.seeds},
              {"grid", w.grid},
              {"notes", w.notes},
              {"tags", w.tags},
              {"state", w.state},
              {"counts", to_json(w.counts)},
              {"progress", total > 0 ? std::min(1.0, w.work_done / total) : 0.0},
              {"eta_seconds", eta ? json(std::round(*eta)) : json(nullptr)},
              {"created_at", iso_time(w.created_at)},
              {"started_at", iso_time(w.started_at)},
              {"finished_at", iso_time(w.finished_at)}};
  if (jobs) out["jobs"] = *jobs;
  return out;
}

json to_json(const JobRecord& j) {
  return {{"id", j.id},
          {"sweep_id", j.sweep_id},
          {"dataset_id", j.dataset_id},
          {"name", j.name},
          {"condition", j.condition},
          {"grid", j.grid},
          {"seed", j.seed},
          {"notes", j.notes},
          {"tags", j.tags},
          {"state", to_string(j.state)},
          {"progress", j.state == JobState::kSucceeded ? 1.0 : j.progress},
          {"epoch", j.epoch},
          {"epochs", j.config.value("epochs", 0)},
          {"error", j.error.empty() ? json(nullptr) : json(j.error)},
          {"attempts", j.attempts},
          {"config", j.config},
          {"test", j.test ? to_json(*j.test) : json(nullptr)},
          {"best_epoch", j.best_epoch > 0 ? json(j.best_epoch) : json(nullptr)},
          {"best_test", j.best_test ? to_json(*j.best_test) : json(nullptr)},
          {"checkpoint", j.state == JobState::kSucceeded && !j.checkpoint_etag.empty()},
          {"created_at", iso_time(j.created_at)},
          {"started_at", iso_time(j.started_at)},
          {"finished_at", iso_time(j.finished_at)},
          {"provenance", j.provenance ? to_json(*j.provenance) : json(nullptr)}};
}

}  // namespace phri::server
