#include "http/guarded_server.h"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <vector>

#include "http/errors.h"
#include "http/reply.h"

namespace phri::server {
namespace {

using Clock = std::chrono::steady_clock;
using Connection = GuardedServer::Connection;

int millis_until(Clock::time_point t) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(t - Clock::now());
  return static_cast<int>(std::max<int64_t>(0, left.count()));
}

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

void close_socket(int fd) {
  ::shutdown(fd, SHUT_RDWR);
  ::close(fd);
}

void address_of(int fd, bool peer, std::string& ip, int& port) {
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  auto* a = reinterpret_cast<sockaddr*>(&addr);
  if ((peer ? ::getpeername(fd, a, &len) : ::getsockname(fd, a, &len)) != 0) return;
  char host[NI_MAXHOST] = {};
  char serv[NI_MAXSERV] = {};
  if (::getnameinfo(a, len, host, sizeof host, serv, sizeof serv,
                    NI_NUMERICHOST | NI_NUMERICSERV) == 0) {
    ip = host;
    port = std::atoi(serv);
  }
}

// One request's reads and writes on a held connection: the bytes the intake already read come
// first, then the socket, each read waiting at most the read timeout and never past the request's
// deadline; either ends the request (failed()).
class GuardedStream : public httplib::Stream {
 public:
  GuardedStream(Connection& c, double read_timeout_s, time_t write_timeout_s,
                Clock::time_point deadline)
      : c_(c),
        read_timeout_ms_(static_cast<int>(read_timeout_s * 1000)),
        write_timeout_ms_(static_cast<int>(write_timeout_s * 1000)),
        deadline_(deadline) {}

  bool failed() const { return failed_; }

  bool is_readable() const override { return c_.consumed < c_.pending.size() || wait(POLLIN); }
  bool is_writable() const override { return wait(POLLOUT); }

  ssize_t read(char* ptr, size_t size) override {
    if (c_.consumed < c_.pending.size()) {
      const size_t n = std::min(size, c_.pending.size() - c_.consumed);
      std::memcpy(ptr, c_.pending.data() + c_.consumed, n);
      c_.consumed += n;
      return static_cast<ssize_t>(n);
    }
    if (!wait(POLLIN)) {
      failed_ = true;
      return -1;
    }
    ssize_t n;
    do {
      n = ::recv(c_.fd, ptr, size, 0);
    } while (n < 0 && errno == EINTR);
    if (n <= 0) failed_ = true;
    return n;
  }

  ssize_t write(const char* ptr, size_t size) override {
    if (!wait(POLLOUT)) return -1;
    ssize_t n;
    do {
      n = ::send(c_.fd, ptr, size, MSG_NOSIGNAL);
    } while (n < 0 && errno == EINTR);
    return n;
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    address_of(c_.fd, true, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    address_of(c_.fd, false, ip, port);
  }
  socket_t socket() const override { return c_.fd; }

 private:
  // True when the socket is ready for `events` within the timeout (reads: and the deadline).
  bool wait(short events) const {
    int timeout =
        events == POLLIN ? std::min(read_timeout_ms_, millis_until(deadline_)) : write_timeout_ms_;
    pollfd p{c_.fd, events, 0};
    int r;
    do {
      r = ::poll(&p, 1, timeout);
    } while (r < 0 && errno == EINTR);
    return r > 0;
  }

  Connection& c_;
  const int read_timeout_ms_;
  const int write_timeout_ms_;
  const Clock::time_point deadline_;
  mutable bool failed_ = false;
};

const char* reason(int status) {
  switch (status) {
    case 408:
      return "Request Timeout";
    case 431:
      return "Request Header Fields Too Large";
    default:
      return "Service Unavailable";
  }
}

// The value of a header in a received header block (request line and headers, lower-cased
// names compared), or empty.
std::string header_value(const std::string& head, const std::string& lower_name) {
  size_t at = head.find("\r\n");
  while (at != std::string::npos && at + 2 < head.size()) {
    const size_t end = head.find("\r\n", at + 2);
    const std::string line = head.substr(at + 2, end == std::string::npos ? end : end - at - 2);
    const size_t colon = line.find(':');
    if (colon == lower_name.size()) {
      bool same = true;
      for (size_t i = 0; i < colon && same; ++i) {
        same = std::tolower(static_cast<unsigned char>(line[i])) == lower_name[i];
      }
      if (same) {
        const size_t v = line.find_first_not_of(" \t", colon + 1);
        return v == std::string::npos ? "" : line.substr(v);
      }
    }
    at = end;
  }
  return "";
}

}  // namespace

GuardedServer::GuardedServer(GuardOptions options) : options_(options) {
  epoll_fd_ = ::epoll_create1(EPOLL_CLOEXEC);
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  epoll_event e{};
  e.events = EPOLLIN;
  e.data.fd = wake_fd_;
  ::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, wake_fd_, &e);
  // httplib's own queue only hands accepted sockets to the intake.
  new_task_queue = [] { return new httplib::ThreadPool(1); };
  set_keep_alive_max_count(1000);  // a kept-alive connection holds no thread
  pool_ = std::make_unique<httplib::ThreadPool>(static_cast<size_t>(std::max(1, options_.threads)));
  intake_ = std::thread([this] { intake_loop(); });
}

GuardedServer::~GuardedServer() {
  stopping_ = true;
  wake();
  if (intake_.joinable()) intake_.join();
  if (pool_) pool_->shutdown();
  for (auto& c : incoming_) close_socket(c->fd);
  for (auto& [fd, c] : held_) close_socket(fd);
  ::close(wake_fd_);
  ::close(epoll_fd_);
}

bool GuardedServer::serve() {
  const bool ok = listen_after_bind();
  stopping_ = true;
  wake();
  if (intake_.joinable()) intake_.join();
  pool_->shutdown();  // the requests already read are answered, then their connections closed
  pool_.reset();
  std::lock_guard<std::mutex> lock(mu_);
  for (auto& c : incoming_) close_socket(c->fd);
  incoming_.clear();
  return ok;
}

bool GuardedServer::process_and_close_socket(socket_t sock) {
  if (stopping_) {
    close_socket(sock);
    return true;
  }
  const int one = 1;
  ::setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  auto c = std::make_unique<Connection>();
  c->fd = sock;
  c->since = Clock::now();
  {
    std::lock_guard<std::mutex> lock(mu_);
    incoming_.push_back(std::move(c));
  }
  wake();
  return true;
}

void GuardedServer::wake() {
  const uint64_t one = 1;
  [[maybe_unused]] ssize_t n = ::write(wake_fd_, &one, sizeof one);
}

void GuardedServer::intake_loop() {
  epoll_event events[64];
  while (!stopping_) {
    const int n = ::epoll_wait(epoll_fd_, events, 64, 50);
    admit_incoming();
    for (int i = 0; i < n; ++i) {
      const int fd = events[i].data.fd;
      if (fd == wake_fd_) {
        uint64_t v;
        [[maybe_unused]] ssize_t r = ::read(wake_fd_, &v, sizeof v);
        continue;
      }
      auto it = held_.find(fd);
      if (it == held_.end()) continue;
      if (!read_available(*it->second)) {
        release(fd);
        close_socket(fd);
        continue;
      }
      evaluate(fd);
    }
    expire(Clock::now());
  }
  admit_incoming();
  for (auto& [fd, c] : held_) close_socket(fd);
  held_.clear();
}

void GuardedServer::admit_incoming() {
  std::deque<std::unique_ptr<Connection>> batch;
  {
    std::lock_guard<std::mutex> lock(mu_);
    batch.swap(incoming_);
  }
  for (auto& c : batch) hold(std::move(c));
}

void GuardedServer::hold(std::unique_ptr<Connection> c) {
  const int fd = c->fd;
  if (c->served == 0 && held_.size() >= options_.max_connections) {
    return refuse(std::move(c), 503, "too_many_connections",
                  "the server holds " + std::to_string(options_.max_connections) +
                      " connections that have not sent a whole request; try again shortly");
  }
  epoll_event e{};
  e.events = EPOLLIN | EPOLLRDHUP;
  e.data.fd = fd;
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &e) != 0) {
    close_socket(fd);
    return;
  }
  held_[fd] = std::move(c);
  evaluate(fd);  // a pipelined request may be there already
}

bool GuardedServer::read_available(Connection& c) {
  char buf[16 << 10];
  while (c.pending.size() <= options_.max_header_bytes + sizeof buf) {
    const ssize_t n = ::recv(c.fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n > 0) {
      const Clock::time_point now = Clock::now();
      if (c.pending.empty()) c.first_byte = now;
      c.last_byte = now;
      c.pending.append(buf, static_cast<size_t>(n));
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return true;
    // Closed by the client (or failed): a whole request already sent is still answered.
    c.peer_closed = true;
    return n == 0 && c.pending.find("\r\n\r\n") != std::string::npos;
  }
  return true;
}

void GuardedServer::evaluate(int fd) {
  Connection& c = *held_.at(fd);
  if (c.scanned == 0) {
    // Line ends between requests (some clients send one after a body) are not a request.
    const size_t start = c.pending.find_first_not_of("\r\n");
    c.pending.erase(0, start == std::string::npos ? c.pending.size() : start);
    if (c.pending.empty()) return;
  }
  const size_t end = c.pending.find("\r\n\r\n", c.scanned >= 3 ? c.scanned - 3 : 0);
  const size_t upto = end == std::string::npos ? c.pending.size() : end + 2;
  // What was searched before may reach one byte past the end's first line end: a '\r', no '\n'.
  if (upto > c.scanned) {
    c.lines +=
        static_cast<size_t>(std::count(c.pending.begin() + static_cast<ptrdiff_t>(c.scanned),
                                       c.pending.begin() + static_cast<ptrdiff_t>(upto), '\n'));
    c.scanned = upto;
  }
  if (c.lines > options_.max_headers + 1) {
    return refuse(
        release(fd), 431, "headers_too_large",
        "a request may carry at most " + std::to_string(options_.max_headers) + " header lines");
  }
  if ((end == std::string::npos ? c.pending.size() : end + 4) > options_.max_header_bytes) {
    return refuse(release(fd), 431, "headers_too_large",
                  "a request's line and headers may hold at most " +
                      std::to_string(options_.max_header_bytes) + " bytes");
  }
  if (end != std::string::npos) dispatch(release(fd));
}

std::unique_ptr<Connection> GuardedServer::release(int fd) {
  auto it = held_.find(fd);
  ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, fd, nullptr);
  std::unique_ptr<Connection> c = std::move(it->second);
  held_.erase(it);
  return c;
}

void GuardedServer::expire(Clock::time_point now) {
  std::vector<std::pair<int, int>> due;  // fd, 0 idle / 1 too slow / 2 silent
  for (const auto& [fd, c] : held_) {
    if (c->pending.empty()) {
      const double limit = c->served == 0 ? options_.request_timeout_s : options_.idle_timeout_s;
      if (now - c->since > seconds(limit)) due.emplace_back(fd, 0);
    } else if (now - c->first_byte > seconds(options_.request_timeout_s)) {
      due.emplace_back(fd, 1);
    } else if (now - c->last_byte > seconds(options_.read_timeout_s)) {
      due.emplace_back(fd, 2);
    }
  }
  for (const auto& [fd, why] : due) {
    std::unique_ptr<Connection> c = release(fd);
    if (why == 0) {
      close_socket(fd);
    } else if (why == 1) {
      refuse(std::move(c), 408, "request_timeout",
             "the request line and headers did not all arrive within " +
                 std::to_string(static_cast<int>(options_.request_timeout_s)) + " s");
    } else {
      refuse(std::move(c), 408, "request_timeout",
             "the client sent nothing for " +
                 std::to_string(static_cast<int>(options_.read_timeout_s)) +
                 " s in the middle of a request");
    }
  }
}

void GuardedServer::refuse(std::unique_ptr<Connection> c, int status, const std::string& code,
                           const std::string& message) {
  const std::string body = dump_json(to_json(ApiError{status, code, message, ""}));
  std::string out =
      "HTTP/1.1 " + std::to_string(status) + " " + reason(status) +
      "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
      "\r\nConnection: close\r\n";
  for (const auto& [name, value] : security_headers()) out += name + ": " + value + "\r\n";
  out += "\r\n" + body;
  [[maybe_unused]] ssize_t n = ::send(c->fd, out.data(), out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  ::shutdown(c->fd, SHUT_WR);
  ::close(c->fd);
  if (options_.on_refusal) options_.on_refusal(status, code);
}

void GuardedServer::dispatch(std::unique_ptr<Connection> c) {
  const size_t end = c->pending.find("\r\n\r\n");
  const std::string head = c->pending.substr(0, end + 2);
  double body_bytes = 0;
  if (!header_value(head, "transfer-encoding").empty()) {
    body_bytes = static_cast<double>(payload_max_length_);
  } else if (header_value(head, "content-length").empty()) {
    // A request with neither header has no body (RFC 9112 §6.3); said explicitly, so that a
    // bodyless POST (curl -X POST) is answered at once instead of waiting for the peer to close.
    c->pending.insert(end + 2, "Content-Length: 0\r\n");
  } else {
    body_bytes = std::strtod(header_value(head, "content-length").c_str(), nullptr);
  }
  // At most a year: a deadline far beyond any body, still within the clock's range.
  const double allowance =
      std::min(3.2e7, options_.request_timeout_s +
                          std::max(0.0, body_bytes) / options_.min_body_bytes_per_s);
  c->deadline = Clock::now() + seconds(allowance);
  Connection* raw = c.release();
  pool_->enqueue([this, raw] { answer(std::unique_ptr<Connection>(raw)); });
}

void GuardedServer::answer(std::unique_ptr<Connection> c) {
  GuardedStream stream(*c, options_.read_timeout_s, write_timeout_sec_, c->deadline);
  bool closed = false;
  const bool last = stopping_ || c->peer_closed || c->served + 1 >= keep_alive_max_count_;
  const bool ok = process_request(stream, last, closed, nullptr);
  ++c->served;
  c->pending.erase(0, c->consumed);
  c->consumed = 0;
  c->scanned = 0;
  c->lines = 0;
  if (!ok || closed || last || stream.failed()) {
    close_socket(c->fd);
    return;
  }
  c->since = Clock::now();
  if (!c->pending.empty()) c->first_byte = c->since;
  {
    std::lock_guard<std::mutex> lock(mu_);
    incoming_.push_back(std::move(c));
  }
  wake();
}

}  // namespace phri::server
