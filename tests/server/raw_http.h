// Raw HTTP over a loopback TCP socket, for the security tests: request bytes exactly as given
// (no client-side normalisation of "..", "%00" or odd request lines), sent at once or slowly.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>

namespace phri::testing {

struct RawReply {
  int status = 0;    // 0: no status line came back
  std::string head;  // status line and headers
  std::string body;
  bool closed = false;  // the server closed the connection
  bool has_header(const std::string& name) const {
    std::string h = "\r\n";
    for (char c : head) h += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    std::string n = "\r\n";
    for (char c : name) n += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return h.find(n + ":") != std::string::npos;
  }
};

class RawConnection {
 public:
  explicit RawConnection(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      ::close(fd_);
      fd_ = -1;
    }
  }
  ~RawConnection() {
    if (fd_ >= 0) ::close(fd_);
  }
  RawConnection(const RawConnection&) = delete;
  RawConnection& operator=(const RawConnection&) = delete;

  bool ok() const { return fd_ >= 0; }

  // False once the peer no longer takes bytes.
  bool send(const std::string& bytes) {
    size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
      if (n <= 0) return false;
      done += static_cast<size_t>(n);
    }
    return true;
  }

  // Reads until the peer closes, one whole answer (by Content-Length) has come, or timeout_s.
  RawReply read_reply(double timeout_s) {
    RawReply out;
    std::string data;
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::milliseconds(static_cast<int>(timeout_s * 1000));
    for (;;) {
      const size_t end = data.find("\r\n\r\n");
      if (end != std::string::npos) {
        out.head = data.substr(0, end);
        const std::string lower_head = [&] {
          std::string h;
          for (char c : out.head)
            h += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
          return h;
        }();
        const size_t cl = lower_head.find("\r\ncontent-length:");
        const size_t length =
            cl == std::string::npos ? 0 : std::strtoull(out.head.c_str() + cl + 17, nullptr, 10);
        if (data.size() >= end + 4 + length) {
          out.body = data.substr(end + 4, length);
          break;
        }
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                            deadline - std::chrono::steady_clock::now())
                            .count();
      if (left <= 0) break;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left)) <= 0) break;
      char buf[1 << 16];
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) {
        out.closed = true;
        break;
      }
      data.append(buf, static_cast<size_t>(n));
    }
    if (out.head.empty()) out.head = data.substr(0, data.find("\r\n\r\n"));
    if (out.head.compare(0, 5, "HTTP/") == 0 && out.head.size() >= 12) {
      out.status = std::atoi(out.head.c_str() + 9);
    }
    return out;
  }

  // True when the server closed the connection within timeout_s (reads and drops what comes).
  bool closed_within(double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::milliseconds(static_cast<int>(timeout_s * 1000));
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                            deadline - std::chrono::steady_clock::now())
                            .count();
      if (left <= 0) return false;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left)) <= 0) return false;
      char buf[4096];
      if (::recv(fd_, buf, sizeof buf, 0) <= 0) return true;
    }
  }

 private:
  int fd_ = -1;
};

// One request with "Connection: close" semantics left to the caller's bytes.
inline RawReply raw_request(int port, const std::string& bytes, double timeout_s = 30) {
  RawConnection c(port);
  if (!c.ok() || !c.send(bytes)) return {};
  return c.read_reply(timeout_s);
}

// "GET <target> HTTP/1.1" with a Host header and Connection: close.
inline RawReply raw_get(int port, const std::string& target, const std::string& extra = "") {
  return raw_request(port, "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1:" +
                               std::to_string(port) + "\r\n" + extra + "Connection: close\r\n\r\n");
}

}  // namespace phri::testing
