// An httplib::Server whose threads never wait for a slow client. Every connection, new or kept
// alive between requests, is held by one intake thread (epoll) until the request line and all its
// headers have arrived; only then does a pool thread parse and answer that one request, after
// which the connection goes back to the intake. A client that trickles its headers, or sends
// nothing, holds a file descriptor and a few bytes, never a thread. Limits on what the intake
// holds (docs/reliability.md#slow-clients):
//
// - a whole-request deadline: the request line and headers within request_timeout_s of the first
//   byte (else 408 request_timeout), silence mid-request at most read_timeout_s (408); the body
//   then within request_timeout_s plus its length at min_body_bytes_per_s;
// - at most max_headers header lines and max_header_bytes bytes of request line and headers
//   (else 431 headers_too_large);
// - an idle kept-alive connection is closed after idle_timeout_s; beyond max_connections held
//   at once, a new connection is answered 503 and closed.
//
// Refusals carry the API's error shape and the security headers, and are reported to
// on_refusal (the /metrics counters). Thread-safe like
// httplib::Server: stop() from any thread ends serve().
#pragma once

#include <sys/epoll.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "http/httplib.h"

namespace phri::server {

struct GuardOptions {
  int threads = 16;  // requests answered at once
  double request_timeout_s = 10;
  double read_timeout_s = 30;
  double idle_timeout_s = 5;
  size_t max_headers = 100;
  size_t max_header_bytes = size_t{64} << 10;
  size_t max_connections = 1024;
  double min_body_bytes_per_s = 64 << 10;
  // Called on the intake thread for each refusal (status, code) before the connection closes;
  // empty: none. It must not block.
  std::function<void(int status, const std::string& code)> on_refusal;
};

class GuardedServer : public httplib::Server {
 public:
  explicit GuardedServer(GuardOptions options = {});
  ~GuardedServer() override;
  GuardedServer(const GuardedServer&) = delete;
  GuardedServer& operator=(const GuardedServer&) = delete;

  // listen_after_bind() until stop(); then the requests being answered finish and every held
  // connection is closed. The result of listen_after_bind().
  bool serve();

  // One client connection and the bytes read from it that no request has consumed yet.
  struct Connection {
    int fd = -1;
    std::string pending;
    size_t consumed = 0;                               // of pending, by the request being answered
    std::chrono::steady_clock::time_point since;       // accepted, or its last answer sent
    std::chrono::steady_clock::time_point first_byte;  // of the request being received
    std::chrono::steady_clock::time_point last_byte;
    std::chrono::steady_clock::time_point deadline;  // for reading the request's body
    size_t scanned = 0;  // bytes of pending searched for the end of the headers
    size_t lines = 0;    // line ends among them
    size_t served = 0;   // requests answered on it
    bool peer_closed = false;
  };

 private:
  using Clock = std::chrono::steady_clock;

  // Called by httplib's accept loop for each new socket: hands it to the intake and returns.
  bool process_and_close_socket(socket_t sock) override;

  void intake_loop();
  // Takes connections handed to the intake (new ones, ones back from an answer).
  void admit_incoming();
  void hold(std::unique_ptr<Connection> c);
  // Reads what the socket has; false when the client closed or failed.
  bool read_available(Connection& c);
  // Dispatches, refuses or keeps waiting for the connection's next request.
  void evaluate(int fd);
  void expire(Clock::time_point now);
  // Stops watching the connection and hands it to the caller.
  std::unique_ptr<Connection> release(int fd);
  void dispatch(std::unique_ptr<Connection> c);
  void refuse(std::unique_ptr<Connection> c, int status, const std::string& code,
              const std::string& message);
  // On a pool thread: answers one request, then hands the connection back or closes it.
  void answer(std::unique_ptr<Connection> c);
  void wake();

  const GuardOptions options_;
  int epoll_fd_ = -1;
  int wake_fd_ = -1;
  std::atomic<bool> stopping_{false};
  std::thread intake_;
  std::unique_ptr<httplib::ThreadPool> pool_;
  std::mutex mu_;                                     // guards incoming_
  std::deque<std::unique_ptr<Connection>> incoming_;  // to be held by the intake
  std::map<int, std::unique_ptr<Connection>> held_;   // intake thread only
};

}  // namespace phri::server
