#include "api/openapi_schemas.h"

#include "phri/train_config.h"

namespace phri::server::openapi {

json ref(const std::string& schema) {
  return {{"$ref", "#/components/schemas/" + schema}};
}

json list_of(const std::string& schema) {
  return {
      {"type", "object"},
      {"required", {"items", "total"}},
      {"properties",
       {{"items", {{"type", "array"}, {"items", ref(schema)}}}, {"total", {{"type", "integer"}}}}}};
}

json json_body(const json& schema) {
  return {{"application/json", {{"schema", schema}}}};
}

json answer(const std::string& description, const json& content) {
  json a = {{"description", description}};
  if (!content.is_null()) a["content"] = content;
  return a;
}

json error_answer(const std::string& description) {
  return answer(description, json_body(ref("Error")));
}

json path_param(const std::string& name, const std::string& description) {
  return {{"name", name},
          {"in", "path"},
          {"required", true},
          {"description", description},
          {"schema", {{"type", "integer"}, {"minimum", name == "index" ? 0 : 1}}}};
}

json query_param(const std::string& name, const json& schema, const std::string& description) {
  return {{"name", name}, {"in", "query"}, {"description", description}, {"schema", schema}};
}

// A reservoir knob as a query parameter: the config key's schema, default and range.
json knob(const std::string& name, const std::string& description) {
  for (const ConfigKeyInfo& key : config_keys()) {
    if (key.name == name) {
      return query_param(name, config_key_schema(key), description + ", in " + key.range);
    }
  }
  return query_param(name, number(), description);
}

json config_key_schema(const ConfigKeyInfo& key) {
  json schema = {{"default", key.default_value}};
  if (key.kind == "enum") {
    schema["type"] = "string";
    schema["enum"] = key.values;
  } else {
    schema["type"] = key.kind == "integer" ? "integer" : "number";
  }
  if (!key.minimum.is_null()) {
    schema["minimum"] = key.minimum;
    if (key.exclusive_minimum) schema["exclusiveMinimum"] = true;
  }
  if (!key.maximum.is_null()) {
    schema["maximum"] = key.maximum;
    if (key.exclusive_maximum) schema["exclusiveMaximum"] = true;
  }
  schema["description"] = key.meaning;
  return schema;
}

json idempotency_key(const std::string& description) {
  return {{"name", "Idempotency-Key"},
          {"in", "header"},
          {"description", description},
          {"schema", {{"type", "string"}, {"maxLength", 200}}}};
}

json paging() {
  return json::array(
      {query_param("limit",
                   {{"type", "integer"}, {"minimum", 1}, {"maximum", 500}, {"default", 50}},
                   "page size"),
       query_param("offset", {{"type", "integer"}, {"minimum", 0}, {"default", 0}},
                   "items to skip")});
}

json state_enum() {
  return {{"type", "string"}, {"enum", {"queued", "running", "succeeded", "failed", "cancelled"}}};
}

json number() {
  return {{"type", "number"}};
}
json integer() {
  return {{"type", "integer"}};
}
json string() {
  return {{"type", "string"}};
}
json nullable(json schema) {
  schema["nullable"] = true;
  return schema;
}
json object(const json& properties, const json& required) {
  // object({}) reaches here as null: an object without named properties.
  json o = {{"type", "object"}, {"properties", properties.is_null() ? json::object() : properties}};
  if (!required.empty()) o["required"] = required;
  return o;
}
json array_of(const json& items) {
  return {{"type", "array"}, {"items", items}};
}
json stat() {
  return object({{"mean", number()}, {"median", number()}, {"std", number()}});
}

namespace {

// What trained a job and what its training cost (docs/api.md#job-provenance).
json provenance() {
  const auto described = [](json schema, const char* description) {
    schema["description"] = description;
    return schema;
  };
  json p = object(
      {{"version", described(string(), "phri's version")},
       {"commit", described(string(),
                            "the git commit phri was built from, as CMake found it when it "
                            "configured the build; -dirty: tracked files differed; unknown: not "
                            "built from a git checkout")},
       {"executor", {{"type", "string"}, {"enum", {"local", "slurm"}}}},
       {"host", described(string(), "the host name of the machine that trained the job")},
       {"threads", described({{"type", "integer"}, {"minimum", 1}}, "training threads")},
       {"cpu_seconds",
        described(number(),
                  "CPU time of the training: the training thread's (local) or the whole "
                  "worker process's (slurm)")},
       {"peak_rss_mb", described(number(),
                                 "peak resident set (MiB) of the process that trained it: the "
                                 "server's, shared by its concurrent jobs (local), or the "
                                 "worker's (slurm)")},
       {"train_wall_seconds", described(number(), "wall time of the training")}},
      {"version", "commit", "executor", "host", "threads", "cpu_seconds", "peak_rss_mb",
       "train_wall_seconds"});
  p["description"] =
      "recorded when the job succeeded or failed (its last attempt's training); null before "
      "and for jobs that finished before phri recorded it";
  return p;
}

}  // namespace

json schemas() {
  json config_properties = json::object();
  for (const ConfigKeyInfo& key : config_keys())
    config_properties[key.name] = config_key_schema(key);
  json config = object(config_properties);
  config["additionalProperties"] = false;
  json condition = {{"type", "string"}, {"pattern", "^[+-]D[+-]A[+-]C$"}, {"example", "+D+A+C"}};
  json metrics =
      object({{"obs_mse", number()}, {"action_mse", number()}, {"policy_mse", number()}});
  json s;
  s["Error"] = object(
      {{"error", object({{"code", string()}, {"message", string()}, {"field", nullable(string())}},
                        {"code", "message", "field"})}},
      {"error"});
  s["Config"] = config;
  s["ConfigKey"] = object(
      {{"name", string()},
       {"meaning", string()},
       {"kind", {{"type", "string"}, {"enum", {"integer", "real", "enum"}}}},
       {"default", {{"description", "the paper preset's value (a number, or a string for enum)"}}},
       {"range", {{"type", "string"}, {"example", "integer 1 … 32"}}},
       {"minimum", number()},
       {"maximum", number()},
       {"exclusive_minimum", {{"type", "boolean"}}},
       {"exclusive_maximum", {{"type", "boolean"}}},
       {"values", array_of(string())}},
      {"name", "meaning", "kind", "default", "range"});
  s["SplitMetrics"] = metrics;
  s["DatasetCreate"] = object(
      {{"name", {{"type", "string"}, {"maxLength", 100}, {"default", "rope"}}},
       {"simulator",
        object({{"seed", {{"type", "integer"}, {"minimum", 0}, {"default", 1}}},
                {"per_condition",
                 {{"type", "array"},
                  {"items", integer()},
                  {"minItems", 3},
                  {"maxItems", 3},
                  {"default", {11, 3, 3}},
                  {"description", "trajectories per condition: [train, val, test]"}}},
                {"steps",
                 {{"type", "integer"}, {"minimum", 2}, {"maximum", 100000}, {"default", 900}}},
                {"stance",
                 {{"type", "string"},
                  {"enum", {"random", "arm", "centered"}},
                  {"default", "random"},
                  {"description",
                   "where the human stands across the robot's plane: uniform in ±0.2 m "
                   "whatever the arm (random), off to the side of the active hand (arm), or "
                   "at 0 (centered)"}}}})}},
      {"simulator"});
  s["DatasetCreate"]["additionalProperties"] = false;
  s["Dataset"] =
      object({{"id", integer()},
              {"name", string()},
              {"source", {{"type", "string"}, {"enum", {"simulator", "import"}}}},
              {"simulator", nullable({{"type", "object"}})},
              {"dt", number()},
              {"obs_dim", integer()},
              {"act_dim", integer()},
              {"trajectories", integer()},
              {"splits", object({{"train", integer()}, {"val", integer()}, {"test", integer()}})},
              {"created_at", {{"type", "string"}, {"format", "date-time"}}}});
  s["TrajectorySummary"] = object({{"index", integer()},
                                   {"file", string()},
                                   {"split", string()},
                                   {"labels", {{"type", "object"}}},
                                   {"steps", integer()}});
  s["Trajectory"] = s["TrajectorySummary"];
  s["Trajectory"]["properties"]["obs"] = array_of(array_of(number()));
  s["Trajectory"]["properties"]["act"] = array_of(array_of(number()));
  s["SweepCreate"] = object(
      {{"name", {{"type", "string"}, {"maxLength", 100}, {"default", "sweep"}}},
       {"dataset_id", integer()},
       {"preset",
        {{"type", "string"}, {"enum", {"paper", "quick", "smoke"}}, {"default", "quick"}}},
       {"conditions",
        {{"type", "array"},
         {"items", condition},
         {"minItems", 1},
         {"maxItems", 8},
         {"description", "default: all 8"}}},
       {"seeds", {{"type", "array"}, {"items", integer()}, {"minItems", 1}, {"maxItems", 1000}}},
       {"num_seeds",
        {{"type", "integer"},
         {"minimum", 1},
         {"maximum", 1000},
         {"description",
          "seeds 0 … n-1; default: the preset's count (paper 20, quick 2, smoke 1)"}}},
       {"config", ref("Config")},
       {"grid",
        {{"type", "object"},
         {"additionalProperties", {{"type", "array"}, {"minItems", 1}}},
         {"description",
          "config keys (not also in config), each with its distinct values, checked as config "
          "overrides; jobs are conditions × grid points × seeds (at most 1000), each with "
          "config = preset + config + its point"}}}},
      {"dataset_id"});
  s["SweepCreate"]["additionalProperties"] = false;
  const json grid_point = {{"type", "object"},
                           {"description", "one value per grid key; {} without a grid"}};
  json counts = object({{"queued", integer()},
                        {"running", integer()},
                        {"succeeded", integer()},
                        {"failed", integer()},
                        {"cancelled", integer()},
                        {"total", integer()}});
  s["Sweep"] = object({{"id", integer()},
                       {"name", string()},
                       {"dataset_id", integer()},
                       {"preset", string()},
                       {"config", ref("Config")},
                       {"overrides", {{"type", "object"}}},
                       {"conditions", array_of(condition)},
                       {"seeds", array_of(integer())},
                       {"grid",
                        {{"type", "object"},
                         {"additionalProperties", {{"type", "array"}}},
                         {"description", "config keys and their values; {} without a grid"}}},
                       {"notes", string()},
                       {"tags", array_of(string())},
                       {"state", state_enum()},
                       {"counts", counts},
                       {"progress", {{"type", "number"}, {"minimum", 0}, {"maximum", 1}}},
                       {"eta_seconds", nullable(number())},
                       {"jobs", array_of(integer())},
                       {"created_at", string()},
                       {"started_at", nullable(string())},
                       {"finished_at", nullable(string())}});
  s["Job"] = object({{"id", integer()},
                     {"sweep_id", integer()},
                     {"dataset_id", integer()},
                     {"name", string()},
                     {"condition", condition},
                     {"grid", grid_point},
                     {"seed", integer()},
                     {"notes", string()},
                     {"tags", array_of(string())},
                     {"state", state_enum()},
                     {"progress", number()},
                     {"epoch", integer()},
                     {"epochs", integer()},
                     {"error", nullable(string())},
                     {"attempts", integer()},
                     {"config", ref("Config")},
                     {"test", nullable(ref("SplitMetrics"))},
                     {"best_epoch", nullable(integer())},
                     {"best_test", nullable(ref("SplitMetrics"))},
                     {"checkpoint", {{"type", "boolean"}}},
                     {"created_at", string()},
                     {"started_at", nullable(string())},
                     {"finished_at", nullable(string())},
                     {"provenance", nullable(ref("Provenance"))}});
  s["Provenance"] = provenance();
  s["Epoch"] = object({{"epoch", integer()},
                       {"loss", number()},
                       {"val_loss", nullable(number())},
                       {"val", ref("SplitMetrics")},
                       {"seconds", number()}});
  s["Metrics"] = object({{"job_id", integer()},
                         {"epochs", array_of(ref("Epoch"))},
                         {"test", nullable(ref("SplitMetrics"))},
                         {"best_epoch", nullable(integer())},
                         {"best_test", nullable(ref("SplitMetrics"))}});
  s["Latent"] =
      object({{"job_id", integer()},
              {"state_dim", integer()},
              {"trajectories", array_of(object({{"trajectory", integer()},
                                                {"split", string()},
                                                {"labels", {{"type", "object"}}},
                                                {"states", array_of(array_of(number()))}}))}});
  json shift = nullable(
      object({{"shift", number()}, {"low", nullable(number())}, {"high", nullable(number())}}));
  shift["description"] =
      "Hodges-Lehmann shift (median of the differences condition - reference) with its Moses "
      "95% interval; an end is null when the seeds are too few for any 95% interval; null for "
      "the reference row";
  json column = stat();
  column["properties"]["p"] = nullable(number());
  column["properties"]["hl"] = shift;
  column["description"] =
      "one metric over seeds; p: two-sided Mann-Whitney U against the reference (exact over "
      "all splits with ties up to 10^6 splits, else normal), null for the reference row";
  json table_row = object({{"condition", condition},
                           {"grid", grid_point},
                           {"n", integer()},
                           {"action_mse", column},
                           {"obs_mse", column},
                           {"policy_mse", column},
                           {"p_action", nullable(number())},
                           {"p_obs", nullable(number())},
                           {"p_policy", nullable(number())}});
  table_row["additionalProperties"] = column;  // every other name in "metrics"
  s["Table"] =
      object({{"sweep_id", integer()},
              {"reference", string()},
              {"grid", {{"type", "object"}, {"description", "the sweep's grid; {} without one"}}},
              {"metrics", array_of(string())},
              {"rows",
               {{"type", "array"},
                {"items", table_row},
                {"description",
                 "a row per condition and grid point (conditions outer); p and hl against the "
                 "reference at the same grid point"}}},
              {"best",
               {{"type", "object"},
                {"additionalProperties", nullable(string())},
                {"description", "per metric, the condition of the row with the lowest mean"}}},
              {"best_grid",
               {{"type", "object"},
                {"additionalProperties", nullable(grid_point)},
                {"description", "grid sweeps only: per metric, the grid point of that row"}}}});
  json series = object({{"mean", array_of(number())}, {"std", array_of(number())}});
  s["Curves"] = object({{"conditions", array_of(object({{"condition", condition},
                                                        {"grid", grid_point},
                                                        {"epochs", array_of(integer())},
                                                        {"n", array_of(integer())},
                                                        {"action_mse", series},
                                                        {"obs_mse", series},
                                                        {"policy_mse", series},
                                                        {"rollout_obs_mse_k10", series},
                                                        {"rollout_obs_mse_k30", series},
                                                        {"dyn_rollout_obs_mse_k10", series},
                                                        {"dyn_rollout_obs_mse_k30", series}}))}});
  json curve =
      object({{"mean", array_of(nullable(number()))}, {"std", array_of(nullable(number()))}});
  s["OpenLoopCurves"] =
      object({{"horizon", integer()},
              {"conditions", array_of(object({{"condition", condition},
                                              {"grid", grid_point},
                                              {"n", integer()},
                                              {"rollout_obs_mse", curve},
                                              {"dyn_rollout_obs_mse", curve}}))}});
  json mean_std_n =
      object({{"mean", nullable(number())}, {"std", nullable(number())}, {"n", integer()}});
  json by_trajectory = object({{"accuracy", nullable(number())},
                               {"low", nullable(number())},
                               {"high", nullable(number())},
                               {"correct", integer()},
                               {"trajectories", integer()}});
  by_trajectory["description"] =
      "test trajectories whose majority k-NN vote is their label, with the Wilson 95% interval";
  json pooled = mean_std_n;
  pooled["properties"].update(by_trajectory["properties"]);
  pooled["description"] =
      "mean/std/n over jobs of each job's trajectory accuracy; accuracy/low/high/correct/"
      "trajectories: the jobs' trajectories pooled, with the Wilson 95% interval";
  json job_factor = by_trajectory;
  job_factor["properties"]["point_accuracy"] = number();
  const auto per_factor = [](const json& value, const char* what) {
    return json{{"type", "object"}, {"additionalProperties", value}, {"description", what}};
  };
  s["Separability"] = object(
      {{"sweep_id", integer()},
       {"k", integer()},
       {"conditions",
        array_of(object(
            {{"condition", condition},
             {"grid", grid_point},
             {"n", integer()},
             {"silhouette", mean_std_n},
             {"knn_accuracy", per_factor(mean_std_n,
                                         "per label (motion, arm, speed): accuracy "
                                         "over test points, mean over jobs")},
             {"knn_trajectory_accuracy",
              per_factor(pooled, "per label: accuracy over test trajectories")},
             {"jobs", array_of(object({{"job_id", integer()},
                                       {"seed", integer()},
                                       {"silhouette", nullable(number())},
                                       {"knn", per_factor(job_factor, "per label")}}))}}))}});
  s["FreeResponse"] = object({{"kind", string()},
                              {"n", integer()},
                              {"neurons", array_of(integer())},
                              {"traces", array_of(array_of(number()))},
                              {"frequencies", array_of(number())},
                              {"spectrum_input", array_of(number())},
                              {"spectrum_free", array_of(number())},
                              {"rms_input", number()},
                              {"rms_free", number()},
                              {"ratio", number()},
                              {"dominant_frequencies", array_of(number())}});
  s["ReservoirMemory"] = object(
      {{"kind", string()},
       {"n", integer()},
       {"seed", integer()},
       {"knobs", object({{"rc_radius", number()}, {"rc_leak", number()}, {"rc_phase", number()}})},
       {"protocol", object({{"input_scale", number()},
                            {"washout", integer()},
                            {"train_steps", integer()},
                            {"test_steps", integer()},
                            {"max_delay", integer()},
                            {"ridge", number()},
                            {"echo_steps", integer()},
                            {"echo_threshold", number()}})},
       {"memory_capacity", number()},
       {"r2", array_of(number())},
       {"echo", object({{"distance", array_of(number())}, {"steps", nullable(integer())}})},
       {"linear_radius", number()}});
  s["Health"] = object({{"status", string()}, {"version", string()}});
  return s;
}

}  // namespace phri::server::openapi
