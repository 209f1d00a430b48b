// SPDX-License-Identifier: MIT
#include "viewer_page.h"

#include <sys/socket.h>
#include <unistd.h>

#include <string>
#include <string_view>

namespace animera::bench {

Status ViewerPage::Open(const net::Endpoint& viewer) {
  fd_ = socket(AF_INET, SOCK_STREAM, 0);
  if (fd_ < 0 || connect(fd_, viewer.sockaddr_ptr(), viewer.sockaddr_length()) != 0) return MakeError("viewer page: cannot connect");
  const std::string upgrade = "GET / HTTP/1.1\r\nHost: " + viewer.ToString() +
                              "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                              "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: animera-viewer\r\n\r\n";
  if (send(fd_, upgrade.data(), upgrade.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(upgrade.size())) return MakeError("viewer page: cannot send");
  char head[512];
  const ssize_t n = recv(fd_, head, sizeof head - 1, 0);
  if (n <= 0 || std::string_view(head, static_cast<size_t>(n)).find(" 101 ") == std::string_view::npos) {
    return MakeError("viewer page: the viewer refused the WebSocket");
  }
  reader_ = std::thread([this] {
    char buffer[65536];
    for (;;) {
      const ssize_t got = recv(fd_, buffer, sizeof buffer, 0);
      if (got <= 0) return;
      bytes_.fetch_add(static_cast<uint64_t>(got), std::memory_order_relaxed);
    }
  });
  return Ok{};
}

ViewerPage::~ViewerPage() {
  if (fd_ >= 0) shutdown(fd_, SHUT_RDWR);
  if (reader_.joinable()) reader_.join();
  if (fd_ >= 0) close(fd_);
}

}  // namespace animera::bench
