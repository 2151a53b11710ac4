// The phri client: subcommands that talk to a running server over its API (--url, default
// $PHRI_URL or http://127.0.0.1:8080; the token from --token or $PHRI_TOKEN). Each prints text,
// or the API's JSON with --json, and exits 0 when done; 2 when the server refused the request
// (its error message and field on stderr), 1 when it could not be reached or failed, and for
// `wait`, 3 when the sweep finished with failed or cancelled jobs; `wait` rides out a server
// that gives no answer for up to --reconnect seconds.
#include <unistd.h>

#include <httplib.h>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli/commands.h"

namespace phri::cli {
namespace {

using nlohmann::json;

constexpr int kRefused = 2, kFailed = 1, kUnfinished = 3;

struct Connection {
  std::string url;
  std::string token;
  bool json_output = false;
};

// An answer of the server, or why there is none; code is the process exit code (0 ok).
struct Answer {
  int code = 0;
  int status = 0;
  std::string unreachable;  // why no answer came (httplib's error); empty when one did
  std::string body;
  std::string content_type;
  json parsed() const { return json::parse(body, nullptr, false); }
};

int fail(int code, const std::string& message) {
  std::fprintf(stderr, "phri: %s\n", message.c_str());
  return code;
}

// The API's error {"error": {"code","message","field"}} as one line.
std::string error_text(const Answer& a) {
  const json j = a.parsed();
  if (j.is_object() && j.contains("error") && j["error"].is_object()) {
    const json& e = j["error"];
    std::string out = e.value("message", std::string("request refused"));
    const std::string field = e.value("field", std::string());
    if (!field.empty()) out += " (field " + field + ")";
    return out + " [" + std::to_string(a.status) + " " + e.value("code", std::string()) + "]";
  }
  return "HTTP " + std::to_string(a.status) + ": " + a.body.substr(0, 200);
}

class Client {
 public:
  explicit Client(const Connection& c) : c_(c), http_(c.url) {
    http_.set_connection_timeout(5);
    http_.set_read_timeout(60);
    if (!c.token.empty()) http_.set_bearer_token_auth(c.token);
  }

  Answer request(const std::string& method, const std::string& path, const std::string& body = "",
                 const httplib::Headers& headers = {}) {
    const std::string full = "/api/v1" + path;
    httplib::Result r = method == "GET"    ? http_.Get(full, headers)
                        : method == "POST" ? http_.Post(full, headers, body, "application/json")
                                           : http_.Delete(full, headers);
    Answer a;
    if (!r) {
      a.unreachable = httplib::to_string(r.error());
      a.code = kFailed;
      if (report_unreachable_)
        fail(kFailed, "cannot reach the server at " + c_.url + ": " + a.unreachable);
      return a;
    }
    a.status = r->status;
    a.body = r->body;
    a.content_type = r->get_header_value("Content-Type");
    if (a.status >= 400) a.code = fail(a.status < 500 ? kRefused : kFailed, error_text(a));
    return a;
  }

  // Whether request() prints "cannot reach the server" (default) or leaves it to the caller.
  void report_unreachable(bool on) { report_unreachable_ = on; }
  const std::string& url() const { return c_.url; }

  // GET of a JSON document; code != 0 when there is none.
  Answer get(const std::string& path) {
    Answer a = request("GET", path);
    if (a.code == 0 && !a.parsed().is_object()) {
      a.code = fail(kFailed, "the server's answer to " + path + " is not JSON");
    }
    return a;
  }

  // Every item of a list route, page by page.
  int list_all(const std::string& path, json* items) {
    *items = json::array();
    const std::string sep = path.find('?') == std::string::npos ? "?" : "&";
    for (int64_t offset = 0;;) {
      Answer a = get(path + sep + "limit=500&offset=" + std::to_string(offset));
      if (a.code != 0) return a.code;
      const json page = a.parsed();
      for (const json& item : page["items"]) items->push_back(item);
      offset += static_cast<int64_t>(page["items"].size());
      if (page["items"].empty() || offset >= page.value("total", int64_t{0})) return 0;
    }
  }

 private:
  Connection c_;
  httplib::Client http_;
  bool report_unreachable_ = true;
};

void add_connection(CLI::App* cmd, Connection* c) {
  const char* url = std::getenv("PHRI_URL");
  const char* token = std::getenv("PHRI_TOKEN");
  c->url = url != nullptr && *url != '\0' ? url : "http://127.0.0.1:8080";
  c->token = token != nullptr ? token : "";
  cmd->add_option("--url", c->url, "Server address (default $PHRI_URL or http://127.0.0.1:8080)");
  cmd->add_option("--token", c->token, "Bearer token (default $PHRI_TOKEN)");
  cmd->add_flag("--json", c->json_output, "Print the API's JSON instead of text");
}

std::string number(const json& v, int digits = 4) {
  if (!v.is_number()) return "—";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v.get<double>());
  return buf;
}

// Percent-encodes all but RFC 3986's unreserved characters, for a path segment or query value.
std::string encoded(const std::string& text) {
  std::string out;
  for (unsigned char ch : text) {
    if (std::isalnum(ch) || ch == '-' || ch == '.' || ch == '_' || ch == '~') {
      out += static_cast<char>(ch);
    } else {
      char buf[4];
      std::snprintf(buf, sizeof buf, "%%%02X", ch);
      out += buf;
    }
  }
  return out;
}

std::string id_text(const json& v) {
  return v.is_string() ? v.get<std::string>() : v.dump();
}

// --- submit -------------------------------------------------------------------------------

struct SubmitArgs {
  Connection c;
  std::string file, name, preset, conditions, seeds_list, key;
  int64_t dataset = 0, num_seeds = 0;
  std::vector<std::string> sets, grid;
  bool wait = false;
};

// "key=value" as a JSON member: a value that reads as JSON (a number) stays one.
json value_of(const std::string& text) {
  json v = json::parse(text, nullptr, false);
  return v.is_discarded() ? json(text) : v;
}

int run_submit(Client& client, const SubmitArgs& a);

int split_assignment(const std::string& s, std::string* key, std::string* value) {
  const size_t eq = s.find('=');
  if (eq == 0 || eq == std::string::npos) {
    return fail(kRefused, "expected key=value, not '" + s + "'");
  }
  *key = s.substr(0, eq);
  *value = s.substr(eq + 1);
  return 0;
}

// The sweep body: the file's JSON, then the flags over it.
int submit_body(const SubmitArgs& a, json* body) {
  *body = json::object();
  if (!a.file.empty()) {
    std::ifstream in(a.file);
    if (!in) return fail(kRefused, "cannot read " + a.file);
    *body = json::parse(in, nullptr, false);
    if (!body->is_object()) return fail(kRefused, a.file + " does not hold a JSON object");
  }
  if (!a.name.empty()) (*body)["name"] = a.name;
  if (!a.preset.empty()) (*body)["preset"] = a.preset;
  if (a.dataset > 0) (*body)["dataset_id"] = a.dataset;
  if (!a.conditions.empty()) {
    json list = json::array();
    std::stringstream in(a.conditions);
    for (std::string c; std::getline(in, c, ',');) list.push_back(c);
    (*body)["conditions"] = list;
  }
  if (a.num_seeds > 0) (*body)["num_seeds"] = a.num_seeds;
  if (!a.seeds_list.empty()) {
    json list = json::array();
    std::stringstream in(a.seeds_list);
    for (std::string s; std::getline(in, s, ',');) list.push_back(value_of(s));
    (*body)["seeds"] = list;
  }
  for (const std::string& s : a.sets) {
    std::string key, value;
    if (int rc = split_assignment(s, &key, &value)) return rc;
    (*body)["config"][key] = value_of(value);
  }
  for (const std::string& g : a.grid) {
    std::string key, values;
    if (int rc = split_assignment(g, &key, &values)) return rc;
    json list = json::array();
    std::stringstream in(values);
    for (std::string v; std::getline(in, v, ',');) list.push_back(value_of(v));
    (*body)["grid"][key] = list;
  }
  if (!body->contains("dataset_id")) {
    return fail(kRefused, "a sweep needs a dataset: --dataset ID or dataset_id in --file");
  }
  return 0;
}

// --- wait ---------------------------------------------------------------------------------

std::string duration(const json& seconds) {
  if (!seconds.is_number()) return "?";
  const long s = std::lround(seconds.get<double>());
  char buf[32];
  if (s >= 3600) {
    std::snprintf(buf, sizeof buf, "%ldh%02ldm", s / 3600, (s % 3600) / 60);
  } else {
    std::snprintf(buf, sizeof buf, "%ldm%02lds", s / 60, s % 60);
  }
  return buf;
}

bool finished(const std::string& state) {
  return state == "succeeded" || state == "failed" || state == "cancelled";
}

struct WaitOptions {
  double interval = 2;     // seconds between polls
  double timeout = 0;      // give up after this many seconds; 0: never
  double reconnect = 300;  // keep polling this long while the server gives no answer; 0: stop
};

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

int wait_for_sweep(Client& client, const Connection& c, const std::string& id,
                   const WaitOptions& o) {
  const bool tty = ::isatty(STDERR_FILENO) == 1;
  const auto start = std::chrono::steady_clock::now();
  auto say = [tty](const std::string& text) {
    std::fprintf(stderr, tty ? "\r%s\033[K\n" : "%s\n", text.c_str());
  };
  std::string last;
  std::optional<std::chrono::steady_clock::time_point> lost;  // since when no answer came
  client.report_unreachable(o.reconnect <= 0);
  for (;;) {
    Answer a = client.get("/sweeps/" + id);
    if (!a.unreachable.empty() && o.reconnect > 0) {
      if (!lost) {
        lost = std::chrono::steady_clock::now();
        say("sweep " + id + ": no answer from the server at " + client.url() + " (" +
            a.unreachable + "); trying again for up to " + number(o.reconnect) + " s");
      }
      if (seconds_since(*lost) >= o.reconnect) {
        return fail(kFailed, "no answer from the server at " + client.url() + " for " +
                                 number(o.reconnect) + " s (" + a.unreachable + ")");
      }
      if (o.timeout > 0 && seconds_since(start) >= o.timeout) {
        return fail(kFailed, "sweep " + id + ": no answer from the server, and " +
                                 number(o.timeout) + " s have passed");
      }
      std::this_thread::sleep_for(std::chrono::duration<double>(o.interval));
      continue;
    }
    if (lost && a.unreachable.empty()) {
      say("sweep " + id + ": the server answers again");
      lost.reset();
      last.clear();
    }
    if (a.code != 0) return a.code;
    const json s = a.parsed();
    const json& n = s["counts"];
    const std::string state = s.value("state", std::string());
    const int64_t done = n.value("succeeded", int64_t{0}) + n.value("failed", int64_t{0}) +
                         n.value("cancelled", int64_t{0});
    char line[200];
    std::snprintf(line, sizeof line,
                  "sweep %s: %s, %lld/%lld jobs done (%lld running, %lld failed), %d%%, ETA %s",
                  id.c_str(), state.c_str(), static_cast<long long>(done),
                  static_cast<long long>(n.value("total", int64_t{0})),
                  static_cast<long long>(n.value("running", int64_t{0})),
                  static_cast<long long>(n.value("failed", int64_t{0})),
                  static_cast<int>(100 * s.value("progress", 0.0)),
                  duration(s["eta_seconds"]).c_str());
    if (line != last) {
      std::fprintf(stderr, tty ? "\r%s\033[K" : "%s\n", line);
      last = line;
    }
    if (finished(state)) {
      if (tty) std::fprintf(stderr, "\n");
      if (c.json_output) std::printf("%s\n", s.dump().c_str());
      return state == "succeeded" ? 0 : kUnfinished;
    }
    if (o.timeout > 0 && seconds_since(start) >= o.timeout) {
      if (tty) std::fprintf(stderr, "\n");
      return fail(kFailed,
                  "sweep " + id + " is still " + state + " after " + number(o.timeout) + " s");
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(o.interval));
  }
}

int run_submit(Client& client, const SubmitArgs& a) {
  json body;
  if (int rc = submit_body(a, &body)) return rc;
  httplib::Headers headers;
  if (!a.key.empty()) headers.emplace("Idempotency-Key", a.key);
  Answer r = client.request("POST", "/sweeps", body.dump(), headers);
  if (r.code != 0) return r.code;
  const json sweep = r.parsed();
  const std::string id = id_text(sweep["id"]);
  if (a.c.json_output && !a.wait) {
    std::printf("%s\n", sweep.dump().c_str());
  } else if (!a.c.json_output) {
    std::printf("%s\n", id.c_str());
    std::fprintf(stderr, "sweep %s: %zu jobs (%s preset)\n", id.c_str(), sweep["jobs"].size(),
                 sweep.value("preset", std::string()).c_str());
  }
  return a.wait ? wait_for_sweep(client, a.c, id, WaitOptions{}) : 0;
}

// --- list, show, table, cancel, download --------------------------------------------------

int print_list(const Connection& c, const std::string& what, const json& items) {
  if (c.json_output) {
    std::printf("%s\n", items.dump().c_str());
    return 0;
  }
  for (const json& i : items) {
    if (what == "sweeps") {
      std::printf("%s\t%s\t%s\t%d%%\t%s\n", id_text(i["id"]).c_str(),
                  i.value("state", std::string()).c_str(), i.value("name", std::string()).c_str(),
                  static_cast<int>(100 * i.value("progress", 0.0)),
                  i.value("preset", std::string()).c_str());
    } else if (what == "jobs") {
      // A grid sweep's job also names its point, e.g. "n_rc=200 lr=0.001".
      std::string point;
      if (i.contains("grid") && i["grid"].is_object()) {
        for (auto it = i["grid"].begin(); it != i["grid"].end(); ++it) {
          point += "\t" + it.key() + "=" + it.value().dump();
        }
      }
      std::printf("%s\t%s\t%s\tseed %s\tepoch %s%s\n", id_text(i["id"]).c_str(),
                  i.value("state", std::string()).c_str(),
                  i.value("condition", std::string()).c_str(), id_text(i["seed"]).c_str(),
                  id_text(i["epoch"]).c_str(), point.c_str());
    } else {
      std::printf("%s\t%s\t%s trajectories\n", id_text(i["id"]).c_str(),
                  i.value("name", std::string()).c_str(), id_text(i["trajectories"]).c_str());
    }
  }
  return 0;
}

// The sweep table as text: per condition (and grid point, a column per grid key) n and mean ±
// std of each metric, with p.
void print_table(const json& t) {
  std::vector<std::string> metrics, keys;
  for (const json& m : t["metrics"]) metrics.push_back(m.get<std::string>());
  if (t.contains("grid") && t["grid"].is_object()) {
    for (auto it = t["grid"].begin(); it != t["grid"].end(); ++it) keys.push_back(it.key());
  }
  std::printf("%-8s", "cond");
  for (const std::string& k : keys) std::printf(" %12s", k.c_str());
  std::printf(" %3s", "n");
  for (const std::string& m : metrics) std::printf("  %-28s", m.c_str());
  std::printf("\n");
  for (const json& row : t["rows"]) {
    std::printf("%-8s", row.value("condition", std::string()).c_str());
    for (const std::string& k : keys) {
      const bool has = row.contains("grid") && row["grid"].contains(k);
      std::printf(" %12s", has ? id_text(row["grid"][k]).c_str() : "");
    }
    std::printf(" %3s", id_text(row["n"]).c_str());
    for (const std::string& m : metrics) {
      const json& col = row[m];
      const std::string cell = number(col["mean"]) + " ± " + number(col["std"], 2) +
                               (col["p"].is_number() ? " p " + number(col["p"], 2) : "");
      std::printf("  %-28s", cell.c_str());
    }
    std::printf("\n");
  }
  if (t.contains("baselines") && t["baselines"].is_object()) {
    for (const json& b : t["baselines"]["rows"]) {
      std::printf("%-*s", static_cast<int>(12 + 13 * keys.size()),
                  b.value("name", std::string()).c_str());
      for (const std::string& m : metrics) {
        std::printf("  %-28s", b.contains(m) ? number(b[m]).c_str() : "");
      }
      std::printf("\n");
    }
  }
}

int write_body(const Answer& a, const std::string& out) {
  if (out.empty() || out == "-") {
    std::fwrite(a.body.data(), 1, a.body.size(), stdout);
    return 0;
  }
  std::ofstream f(out, std::ios::binary | std::ios::trunc);
  f.write(a.body.data(), static_cast<std::streamsize>(a.body.size()));
  f.close();
  if (!f) return fail(kFailed, "cannot write " + out);
  std::fprintf(stderr, "wrote %s (%zu bytes)\n", out.c_str(), a.body.size());
  return 0;
}

}  // namespace

void register_client(CLI::App& app, int* exit_code) {
  auto submit = std::make_shared<SubmitArgs>();
  CLI::App* cmd = app.add_subcommand(
      "submit", "Submit a sweep to a server (JSON file and/or flags); prints its id");
  add_connection(cmd, &submit->c);
  cmd->add_option("--file", submit->file, "JSON body of POST /sweeps; flags override its fields");
  cmd->add_option("--dataset", submit->dataset, "Dataset id")->check(CLI::PositiveNumber);
  cmd->add_option("--name", submit->name, "Sweep name");
  cmd->add_option("--preset", submit->preset, "paper | quick | smoke");
  cmd->add_option("--conditions", submit->conditions, "Comma-separated, e.g. +D+A+C,-D-A-C");
  cmd->add_option("--num-seeds", submit->num_seeds, "Seeds 0 … N-1")->check(CLI::PositiveNumber);
  cmd->add_option("--seeds", submit->seeds_list, "Comma-separated seeds");
  cmd->add_option("--set", submit->sets, "Config override key=value (repeatable)");
  cmd->add_option("--grid", submit->grid, "Grid key=v1,v2,… (repeatable)");
  cmd->add_flag("--wait", submit->wait, "Wait for the sweep to finish, with progress");
  cmd->add_option("--key", submit->key,
                  "Idempotency-Key: submitting the same body with the same key again returns the "
                  "sweep the first made");
  cmd->callback([submit, exit_code] {
    Client client(submit->c);
    *exit_code = run_submit(client, *submit);
  });

  auto list = std::make_shared<std::pair<Connection, std::string>>();
  auto list_filters = std::make_shared<std::vector<std::string>>();
  cmd = app.add_subcommand("list", "List sweeps, jobs or datasets of a server");
  add_connection(cmd, &list->first);
  cmd->add_option("what", list->second, "sweeps | jobs | datasets")
      ->required()
      ->check(CLI::IsMember({"sweeps", "jobs", "datasets"}));
  cmd->add_option("--filter", *list_filters,
                  "Query filter key=value, e.g. sweep_id=3, state=failed");
  cmd->callback([list, list_filters, exit_code] {
    Client client(list->first);
    std::string path = "/" + list->second;
    for (size_t i = 0; i < list_filters->size(); ++i) {
      std::string key, value;
      if ((*exit_code = split_assignment((*list_filters)[i], &key, &value)) != 0) return;
      path += (i == 0 ? "?" : "&") + key + "=" + encoded(value);
    }
    json items;
    *exit_code = client.list_all(path, &items);
    if (*exit_code == 0) *exit_code = print_list(list->first, list->second, items);
  });

  auto show = std::make_shared<std::tuple<Connection, std::string, std::string>>();
  cmd = app.add_subcommand("show", "Show one sweep, job or dataset as JSON");
  add_connection(cmd, &std::get<0>(*show));
  cmd->add_option("what", std::get<1>(*show), "sweep | job | dataset")
      ->required()
      ->check(CLI::IsMember({"sweep", "job", "dataset"}));
  cmd->add_option("id", std::get<2>(*show), "Its id")->required();
  cmd->callback([show, exit_code] {
    Client client(std::get<0>(*show));
    Answer a = client.get("/" + std::get<1>(*show) + "s/" + encoded(std::get<2>(*show)));
    *exit_code = a.code;
    if (a.code == 0) std::printf("%s\n", a.parsed().dump(2).c_str());
  });

  auto wait = std::make_shared<std::tuple<Connection, std::string, WaitOptions>>();
  cmd = app.add_subcommand("wait",
                           "Wait for a sweep to finish, printing its progress; exit 3 when a job "
                           "failed or was cancelled");
  add_connection(cmd, &std::get<0>(*wait));
  cmd->add_option("sweep", std::get<1>(*wait), "Sweep id")->required();
  WaitOptions& o = std::get<2>(*wait);
  cmd->add_option("--interval", o.interval, "Seconds between polls")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  cmd->add_option("--timeout", o.timeout, "Give up after this many seconds (exit 1); 0: never")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--reconnect", o.reconnect,
                  "While the server gives no answer (down, restarting, stopped), keep trying "
                  "this many seconds before giving up (exit 1); 0: give up at once")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->callback([wait, exit_code] {
    Client client(std::get<0>(*wait));
    *exit_code = wait_for_sweep(client, std::get<0>(*wait), std::get<1>(*wait), std::get<2>(*wait));
  });

  auto table = std::make_shared<std::tuple<Connection, std::string, bool>>();
  cmd = app.add_subcommand("table", "Print a sweep's results table (text, --csv or --json)");
  add_connection(cmd, &std::get<0>(*table));
  cmd->add_option("sweep", std::get<1>(*table), "Sweep id")->required();
  cmd->add_flag("--csv", std::get<2>(*table), "The table as CSV (GET /sweeps/{id}/table.csv)");
  cmd->callback([table, exit_code] {
    Client client(std::get<0>(*table));
    const std::string base = "/sweeps/" + encoded(std::get<1>(*table));
    if (std::get<2>(*table)) {
      Answer a = client.request("GET", base + "/table.csv");
      *exit_code = a.code == 0 ? write_body(a, "") : a.code;
      return;
    }
    Answer a = client.get(base + "/table");
    *exit_code = a.code;
    if (a.code != 0) return;
    if (std::get<0>(*table).json_output) {
      std::printf("%s\n", a.parsed().dump().c_str());
    } else {
      print_table(a.parsed());
    }
  });

  auto cancel = std::make_shared<std::tuple<Connection, std::string, std::string>>();
  cmd = app.add_subcommand("cancel", "Cancel a sweep's unfinished jobs, or one job");
  add_connection(cmd, &std::get<0>(*cancel));
  cmd->add_option("what", std::get<1>(*cancel), "sweep | job")
      ->required()
      ->check(CLI::IsMember({"sweep", "job"}));
  cmd->add_option("id", std::get<2>(*cancel), "Its id")->required();
  cmd->callback([cancel, exit_code] {
    Client client(std::get<0>(*cancel));
    Answer a = client.request(
        "POST", "/" + std::get<1>(*cancel) + "s/" + encoded(std::get<2>(*cancel)) + "/cancel",
        "{}");
    *exit_code = a.code;
    if (a.code != 0) return;
    if (std::get<0>(*cancel).json_output) {
      std::printf("%s\n", a.body.c_str());
    } else {
      std::fprintf(stderr, "%s %s: cancel asked\n", std::get<1>(*cancel).c_str(),
                   std::get<2>(*cancel).c_str());
    }
  });

  auto download = std::make_shared<std::tuple<Connection, std::string, std::string, std::string>>();
  std::get<2>(*download) = "checkpoint";
  cmd = app.add_subcommand("download", "Download a job's checkpoint, metrics or latents");
  add_connection(cmd, &std::get<0>(*download));
  cmd->add_option("job", std::get<1>(*download), "Job id")->required();
  cmd->add_option("--what", std::get<2>(*download),
                  "checkpoint | metrics.csv | metrics | latent.tsv | latent-meta.tsv")
      ->check(
          CLI::IsMember({"checkpoint", "metrics.csv", "metrics", "latent.tsv", "latent-meta.tsv"}))
      ->capture_default_str();
  cmd->add_option("--out", std::get<3>(*download), "File to write (default: stdout)");
  cmd->callback([download, exit_code] {
    Client client(std::get<0>(*download));
    Answer a = client.request(
        "GET", "/jobs/" + encoded(std::get<1>(*download)) + "/" + std::get<2>(*download));
    *exit_code = a.code == 0 ? write_body(a, std::get<3>(*download)) : a.code;
  });
}

}  // namespace phri::cli
