// Starts the real phri binary (phri_binary()) as `phri serve --port 0` on a temporary data folder
// and talks to it over HTTP on 127.0.0.1, for the API tests. Each ServerProcess owns its child
// and kills it when destroyed; each ScratchDir (scratch_dir.h) removes its folder.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "http/httplib.h"
#include "phri_binary.h"
#include "scratch_dir.h"

namespace phri::testing {

using nlohmann::json;
namespace fs = std::filesystem;

// Builds under sanitizers run several times slower; timeouts scale by this.
inline double slowdown() {
  return std::getenv("PHRI_SANITIZED") ? 6.0 : 1.0;
}

struct Reply {
  int status = 0;  // 0: no answer
  std::string body;
  httplib::Headers headers;
  json parsed() const {
    json j = json::parse(body, nullptr, false);
    return j;
  }
  std::string header(const std::string& name) const {
    auto it = headers.find(name);
    return it == headers.end() ? "" : it->second;
  }
};

class ServerProcess {
 public:
  // data_dir: the server's --data; extra: more arguments; env: NAME=VALUE pairs to set.
  ServerProcess(fs::path data_dir, std::vector<std::string> extra = {},
                std::vector<std::string> env = {})
      : data_dir_(std::move(data_dir)), extra_(std::move(extra)), env_(std::move(env)) {
    ::signal(SIGPIPE, SIG_IGN);  // a server that closes mid-request must not end the test
  }
  ~ServerProcess() { kill9(); }

  // Starts the binary and waits for "listening on http://127.0.0.1:PORT". False (with the log
  // in log()) when it exits or does not listen in time.
  bool start(double timeout_s = 60) {
    static int instances = 0;
    if (id_ == 0) id_ = ++instances;
    log_path_ =
        data_dir_.parent_path() / (data_dir_.filename().string() + "-server-" +
                                   std::to_string(id_) + "-" + std::to_string(++starts_) + ".log");
    std::vector<std::string> args = {phri_binary(), "serve",
                                     "--port",      std::to_string(port_request_),
                                     "--data",      data_dir_.string()};
    args.insert(args.end(), extra_.begin(), extra_.end());
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(log_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 2);
      ::dup2(fd, 1);
      for (const std::string& e : env_) ::putenv(const_cast<char*>(e.c_str()));
      std::vector<char*> argv;
      for (std::string& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    const auto deadline =
        std::chrono::steady_clock::now() +
        std::chrono::milliseconds(static_cast<int>(timeout_s * 1000 * slowdown()));
    while (std::chrono::steady_clock::now() < deadline) {
      const std::string text = log();
      const std::string marker = "listening on http://127.0.0.1:";
      const size_t at = text.find(marker);
      // The whole line: a log read while it is being written may end after the marker.
      if (at != std::string::npos && text.find('\n', at) != std::string::npos) {
        port_ = std::atoi(text.c_str() + at + marker.size());
        return port_ > 0;
      }
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        exit_status_ = status;
        pid_ = -1;
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

  // The port the next start() listens on (default 0: any free port), e.g. port() of the start
  // before, so that clients of a restarted server find it again.
  void set_port(int port) { port_request_ = port; }

  // The process's exit code after it ended by itself (-1 when still running or killed).
  int wait_exit(double timeout_s = 30) {
    const auto deadline =
        std::chrono::steady_clock::now() +
        std::chrono::milliseconds(static_cast<int>(timeout_s * 1000 * slowdown()));
    while (pid_ > 0 && std::chrono::steady_clock::now() < deadline) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        exit_status_ = status;
        pid_ = -1;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (pid_ > 0) return -1;
    return WIFEXITED(exit_status_) ? WEXITSTATUS(exit_status_) : -1;
  }

  // SIGTERM, then the exit code (waits for the clean shutdown).
  int terminate(double timeout_s = 60) {
    if (pid_ <= 0) return -1;
    ::kill(pid_, SIGTERM);
    return wait_exit(timeout_s);
  }

  // Ends the server. One that had already ended by itself (a crash, a sanitizer's report) gets
  // its log printed, so that the test's failure shows why.
  void kill9() {
    if (pid_ <= 0) return;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      std::cerr << "the server (pid " << pid_ << ") had ended by itself, status " << status
                << "; its log:\n"
                << log() << std::endl;
    } else {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, &status, 0);
    }
    pid_ = -1;
  }

  int port() const { return port_; }
  std::string log() const {
    std::ifstream in(log_path_);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

  Reply request(const std::string& method, const std::string& path, const std::string& body = "",
                const std::string& content_type = "application/json",
                const httplib::Headers& headers = {}) const {
    httplib::Client client("127.0.0.1", port_);
    client.set_read_timeout(120, 0);
    client.set_write_timeout(120, 0);
    auto send = [&]() {
      if (method == "POST") return client.Post(path.c_str(), headers, body, content_type.c_str());
      if (method == "PUT") return client.Put(path.c_str(), headers, body, content_type.c_str());
      if (method == "PATCH") return client.Patch(path.c_str(), headers, body, content_type.c_str());
      if (method == "DELETE") return client.Delete(path.c_str(), headers);
      return client.Get(path.c_str(), headers);
    };
    httplib::Result r = send();
    Reply out;
    if (!r) return out;
    out.status = r->status;
    out.body = r->body;
    out.headers = r->headers;
    return out;
  }
  Reply get(const std::string& path, const httplib::Headers& headers = {}) const {
    return request("GET", path, "", "", headers);
  }
  Reply post(const std::string& path, const json& body,
             const httplib::Headers& headers = {}) const {
    return request("POST", path, body.dump(), "application/json", headers);
  }

  // Polls GET path until pred(body) holds; false on timeout.
  template <typename Pred>
  bool wait_for(const std::string& path, Pred pred, double timeout_s = 60) const {
    const auto deadline =
        std::chrono::steady_clock::now() +
        std::chrono::milliseconds(static_cast<int>(timeout_s * 1000 * slowdown()));
    while (std::chrono::steady_clock::now() < deadline) {
      Reply r = get(path);
      if (r.status == 200 && pred(r.parsed())) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

 private:
  fs::path data_dir_;
  std::vector<std::string> extra_;
  std::vector<std::string> env_;
  fs::path log_path_;
  pid_t pid_ = -1;
  int port_ = 0;
  int starts_ = 0;
  int port_request_ = 0;
  int id_ = 0;
  int exit_status_ = 0;
};

// A small simulated dataset: 8 conditions × (1 train, 1 val, 1 test) trajectories of `steps`.
inline json tiny_dataset(int steps = 60, int seed = 1) {
  return {{"name", "tiny"},
          {"simulator", {{"seed", seed}, {"per_condition", {1, 1, 1}}, {"steps", steps}}}};
}

// The numbers of a job's metrics (GET /jobs/ID/metrics) without the wall times: what two runs
// of the same job must share.
inline json numbers(json metrics) {
  for (json& e : metrics["epochs"]) e.erase("seconds");
  return {{"epochs", metrics["epochs"]}, {"test", metrics["test"]}};
}

// True when a job state is final.
inline bool is_final_state(const std::string& s) {
  return s == "succeeded" || s == "failed" || s == "cancelled";
}

}  // namespace phri::testing
