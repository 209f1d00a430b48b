// SPDX-License-Identifier: MIT
#include "net/udp_socket.h"

#include <fcntl.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cassert>
#include <cerrno>
#include <cstring>
#include <new>
#include <system_error>
#include <utility>

namespace animera::net {
namespace {

constexpr size_t kSlotAlignment = 64;

// Room for the SCM_TIMESTAMPNS message with headroom for one more, aligned as cmsghdr requires.
union ControlSpace {
  cmsghdr align;
  unsigned char bytes[2 * CMSG_SPACE(sizeof(timespec))];
};

struct AlignedDelete {
  void operator()(uint8_t* p) const { ::operator delete(p, std::align_val_t{kSlotAlignment}); }
};

Error SystemError(const std::string& what, int error) { return MakeError(what + ": " + ErrnoText(error)); }

bool IsBackpressure(int error) { return error == EAGAIN || error == EWOULDBLOCK || error == ENOBUFS; }

int64_t ClockNs(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + static_cast<int64_t>(ts.tv_nsec);
}

}  // namespace

uint64_t MonotonicNowNs() { return static_cast<uint64_t>(ClockNs(CLOCK_MONOTONIC)); }

int64_t RealtimeMinusMonotonicNs(ClockRead read) {
  if (read == nullptr) read = ClockNs;
  // The realtime read sits between two monotonic ones; their midpoint is its best monotonic match, off
  // by at most half their distance. A pair this close was not interrupted: no need to try again.
  constexpr int64_t kCloseEnoughNs = 250;
  int64_t best_offset = 0, best_window = INT64_MAX;
  for (int i = 0; i < kOffsetReads && best_window > kCloseEnoughNs; ++i) {
    const int64_t before = read(CLOCK_MONOTONIC);
    const int64_t realtime = read(CLOCK_REALTIME);
    const int64_t after = read(CLOCK_MONOTONIC);
    if (after - before < best_window) {
      best_window = after - before;
      best_offset = realtime - (before + (after - before) / 2);
    }
  }
  return best_offset;
}

uint64_t ArrivalMonotonicNs(const ReceivedDatagram& d, int64_t realtime_minus_monotonic_ns) {
  if (d.kernel_realtime_ns == 0) return d.receive_time_ns;
  const int64_t arrival = static_cast<int64_t>(d.kernel_realtime_ns) - realtime_minus_monotonic_ns;
  if (arrival <= 0 || static_cast<uint64_t>(arrival) > d.receive_time_ns) return d.receive_time_ns;
  return static_cast<uint64_t>(arrival);
}

std::string ErrnoText(int error) { return std::error_code(error < 0 ? -error : error, std::generic_category()).message(); }

// --- ReceiveBatch -----------------------------------------------------------------------------------

struct ReceiveBatch::Storage {
  size_t slots = 0, slot_capacity = 0, stride = 0, count = 0;
  std::unique_ptr<uint8_t[], AlignedDelete> slab;
  std::unique_ptr<mmsghdr[]> headers;
  std::unique_ptr<iovec[]> iov;
  std::unique_ptr<sockaddr_storage[]> names;
  std::unique_ptr<ControlSpace[]> control;
  std::unique_ptr<ReceivedDatagram[]> out;
};

ReceiveBatch::ReceiveBatch(size_t slots, size_t slot_capacity) : storage_(std::make_unique<Storage>()) {
  assert(slot_capacity > 0);
  Storage& s = *storage_;
  s.slots = slots;
  s.slot_capacity = slot_capacity;
  // Each slot starts on its own cache line, so decoding one never shares a line with the next.
  s.stride = (slot_capacity + kSlotAlignment - 1) / kSlotAlignment * kSlotAlignment;
  s.slab.reset(static_cast<uint8_t*>(::operator new(s.stride * (slots == 0 ? 1 : slots), std::align_val_t{kSlotAlignment})));
  s.headers = std::make_unique<mmsghdr[]>(slots);
  s.iov = std::make_unique<iovec[]>(slots);
  s.names = std::make_unique<sockaddr_storage[]>(slots);
  s.control = std::make_unique<ControlSpace[]>(slots);
  s.out = std::make_unique<ReceivedDatagram[]>(slots);
  for (size_t i = 0; i < slots; ++i) {
    s.iov[i] = iovec{s.slab.get() + i * s.stride, slot_capacity};
    msghdr& m = s.headers[i].msg_hdr;
    m.msg_name = &s.names[i];
    m.msg_iov = &s.iov[i];
    m.msg_iovlen = 1;
    m.msg_control = s.control[i].bytes;
  }
}

ReceiveBatch::~ReceiveBatch() = default;
ReceiveBatch::ReceiveBatch(ReceiveBatch&&) noexcept = default;
ReceiveBatch& ReceiveBatch::operator=(ReceiveBatch&&) noexcept = default;

size_t ReceiveBatch::capacity() const { return storage_->slots; }
size_t ReceiveBatch::slot_capacity() const { return storage_->slot_capacity; }
size_t ReceiveBatch::size() const { return storage_->count; }
const ReceivedDatagram& ReceiveBatch::operator[](size_t i) const {
  assert(i < storage_->count);
  return storage_->out[i];
}
std::span<const ReceivedDatagram> ReceiveBatch::datagrams() const { return {storage_->out.get(), storage_->count}; }

// --- SendBatch --------------------------------------------------------------------------------------

struct SendBatch::Storage {
  size_t capacity = 0, count = 0;
  std::unique_ptr<mmsghdr[]> headers;
  std::unique_ptr<iovec[]> iov;
  std::unique_ptr<Endpoint[]> destinations;
  std::unique_ptr<bool[]> sent;
};

SendBatch::SendBatch(size_t capacity) : storage_(std::make_unique<Storage>()) {
  Storage& s = *storage_;
  s.capacity = capacity;
  s.headers = std::make_unique<mmsghdr[]>(capacity);
  s.iov = std::make_unique<iovec[]>(2 * capacity);  // a payload and a trailer each
  s.destinations = std::make_unique<Endpoint[]>(capacity);
  s.sent = std::make_unique<bool[]>(capacity);
}

SendBatch::~SendBatch() = default;
SendBatch::SendBatch(SendBatch&&) noexcept = default;
SendBatch& SendBatch::operator=(SendBatch&&) noexcept = default;

bool SendBatch::Add(std::span<const uint8_t> payload, const Endpoint& destination, std::span<const uint8_t> trailer) {
  Storage& s = *storage_;
  if (s.count == s.capacity) return false;
  const size_t i = s.count++;
  s.destinations[i] = destination;
  s.sent[i] = false;
  // sendmmsg only reads the payload and the address; iovec and msghdr are just not const-qualified.
  s.iov[2 * i] = iovec{const_cast<uint8_t*>(payload.data()), payload.size()};
  s.iov[2 * i + 1] = iovec{const_cast<uint8_t*>(trailer.data()), trailer.size()};
  msghdr& m = s.headers[i].msg_hdr;
  m = msghdr{};
  m.msg_name = destination.valid() ? const_cast<sockaddr*>(s.destinations[i].sockaddr_ptr()) : nullptr;
  m.msg_namelen = destination.sockaddr_length();
  m.msg_iov = &s.iov[2 * i];
  m.msg_iovlen = trailer.empty() ? 1 : 2;
  return true;
}

void SendBatch::Clear() { storage_->count = 0; }
bool SendBatch::sent(size_t i) const { return i < storage_->count && storage_->sent[i]; }
size_t SendBatch::size() const { return storage_->count; }
size_t SendBatch::capacity() const { return storage_->capacity; }

// --- UdpSocket --------------------------------------------------------------------------------------

UdpSocket::~UdpSocket() { Close(); }

UdpSocket::UdpSocket(UdpSocket&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}

UdpSocket& UdpSocket::operator=(UdpSocket&& other) noexcept {
  if (this != &other) {
    Close();
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

void UdpSocket::Close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

Result<UdpSocket> UdpSocket::Bind(const Endpoint& local, const SocketOptions& options) {
  const std::string where = "udp socket " + local.ToString();
  if (!local.valid()) return MakeError(where + ": no address to bind");
  const int fd = ::socket(local.family(), SOCK_DGRAM | SOCK_CLOEXEC | (options.nonblocking ? SOCK_NONBLOCK : 0), 0);
  if (fd < 0) return SystemError(where + ": socket", errno);
  UdpSocket socket(fd);
  const auto set = [&](int option, int value, const char* name) -> Status {
    if (::setsockopt(fd, SOL_SOCKET, option, &value, sizeof value) != 0) return SystemError(where + ": " + name, errno);
    return Ok{};
  };
  if (options.receive_buffer_bytes > 0) {
    if (Status s = set(SO_RCVBUF, options.receive_buffer_bytes, "SO_RCVBUF"); !s) return s.error();
  }
  if (options.send_buffer_bytes > 0) {
    if (Status s = set(SO_SNDBUF, options.send_buffer_bytes, "SO_SNDBUF"); !s) return s.error();
  }
  if (options.kernel_timestamps) {
    if (Status s = set(SO_TIMESTAMPNS, 1, "SO_TIMESTAMPNS"); !s) return s.error();
  }
  if (options.reuse_address) {
    if (Status s = set(SO_REUSEADDR, 1, "SO_REUSEADDR"); !s) return s.error();
  }
  if (::bind(fd, local.sockaddr_ptr(), local.sockaddr_length()) != 0) return SystemError(where + ": bind", errno);
  return socket;
}

Status UdpSocket::JoinGroup(const Endpoint& group, const std::string& interface) {
  const std::string where = "udp socket " + LocalEndpoint().ToString() + ": join " + group.WithPort(0).ToString();
  if (!group.is_multicast()) return MakeError(where + ": not a multicast group");
  unsigned only = 0;
  if (!interface.empty()) {
    Result<unsigned> index = InterfaceIndex(interface);
    if (!index) return MakeError(where + ": " + index.message());
    only = *index;
  }
  ifaddrs* interfaces = nullptr;
  if (::getifaddrs(&interfaces) != 0) return SystemError(where + ": getifaddrs", errno);
  int joined = 0, last_error = ENODEV;
  for (const ifaddrs* i = interfaces; i != nullptr; i = i->ifa_next) {
    if (i->ifa_addr == nullptr || i->ifa_addr->sa_family != group.family() || (i->ifa_flags & IFF_UP) == 0) continue;
    const unsigned index = ::if_nametoindex(i->ifa_name);
    if (only != 0 && index != only) continue;
    int result = 0;
    if (group.is_v4()) {
      ip_mreqn membership{};
      membership.imr_multiaddr = reinterpret_cast<const sockaddr_in*>(group.sockaddr_ptr())->sin_addr;
      membership.imr_ifindex = static_cast<int>(index);
      result = ::setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &membership, sizeof membership);
    } else {
      ipv6_mreq membership{};
      membership.ipv6mr_multiaddr = reinterpret_cast<const sockaddr_in6*>(group.sockaddr_ptr())->sin6_addr;
      membership.ipv6mr_interface = index;
      result = ::setsockopt(fd_, IPPROTO_IPV6, IPV6_JOIN_GROUP, &membership, sizeof membership);
    }
    if (result == 0) {
      ++joined;
    } else if (errno != EADDRINUSE) {  // EADDRINUSE: the interface is joined already, through another of its addresses
      last_error = errno;
    }
  }
  ::freeifaddrs(interfaces);
  if (joined == 0) return SystemError(where + ": no interface took it", last_error);
  return Ok{};
}

Status UdpSocket::SetMulticastSending(int family, uint8_t ttl, unsigned interface_index) {
  const std::string where = "udp socket " + LocalEndpoint().ToString() + ": multicast";
  const int hops = ttl, loop = 1;
  int result = 0;
  if (family == AF_INET) {
    const unsigned char ttl_byte = ttl, loop_byte = 1;
    ip_mreqn out{};
    out.imr_ifindex = static_cast<int>(interface_index);
    result = ::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_TTL, &ttl_byte, sizeof ttl_byte) |
             ::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_LOOP, &loop_byte, sizeof loop_byte) |
             (interface_index != 0 ? ::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_IF, &out, sizeof out) : 0);
  } else {
    result = ::setsockopt(fd_, IPPROTO_IPV6, IPV6_MULTICAST_HOPS, &hops, sizeof hops) |
             ::setsockopt(fd_, IPPROTO_IPV6, IPV6_MULTICAST_LOOP, &loop, sizeof loop) |
             (interface_index != 0 ? ::setsockopt(fd_, IPPROTO_IPV6, IPV6_MULTICAST_IF, &interface_index, sizeof interface_index) : 0);
  }
  if (result != 0) return SystemError(where, errno);
  return Ok{};
}

Result<unsigned> InterfaceIndex(const std::string& name) {
  const unsigned index = ::if_nametoindex(name.c_str());
  if (index == 0) return MakeError("no network interface named '" + name + "'");
  return index;
}

Status UdpSocket::Connect(const Endpoint& peer) {
  if (::connect(fd_, peer.sockaddr_ptr(), peer.sockaddr_length()) != 0) {
    return SystemError("udp socket: connect to " + peer.ToString(), errno);
  }
  return Ok{};
}

Endpoint UdpSocket::LocalEndpoint() const {
  sockaddr_storage address{};
  socklen_t length = sizeof address;
  if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length) != 0) return Endpoint();
  return Endpoint::FromSockaddr(reinterpret_cast<const sockaddr*>(&address), length);
}

int UdpSocket::Receive(ReceiveBatch& batch) { return ReceiveWith(batch, MSG_DONTWAIT); }
int UdpSocket::ReceiveWaiting(ReceiveBatch& batch) { return ReceiveWith(batch, MSG_WAITFORONE); }

Status UdpSocket::SetBlocking(bool blocking) {
  const int flags = fcntl(fd_, F_GETFL);
  if (flags < 0 || fcntl(fd_, F_SETFL, blocking ? flags & ~O_NONBLOCK : flags | O_NONBLOCK) < 0) {
    return MakeError("socket " + LocalEndpoint().ToString() + ": cannot change blocking mode: " + ErrnoText(errno));
  }
  return Ok{};
}

Status UdpSocket::SetReceiveTimeout(uint64_t timeout_ns) {
  const timeval t{static_cast<time_t>(timeout_ns / 1'000'000'000), static_cast<suseconds_t>(timeout_ns % 1'000'000'000 / 1000)};
  if (setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &t, sizeof t) != 0) {
    return MakeError("socket " + LocalEndpoint().ToString() + ": cannot set the receive timeout: " + ErrnoText(errno));
  }
  return Ok{};
}

int UdpSocket::ReceiveWith(ReceiveBatch& batch, int flags) {
  ReceiveBatch::Storage& s = *batch.storage_;
  s.count = 0;
  if (s.slots == 0) return 0;
  // The kernel overwrites these lengths and flags on every call.
  for (size_t i = 0; i < s.slots; ++i) {
    msghdr& m = s.headers[i].msg_hdr;
    m.msg_namelen = sizeof(sockaddr_storage);
    m.msg_controllen = sizeof(ControlSpace);
    m.msg_flags = 0;
    s.headers[i].msg_len = 0;
  }
  int n;
  do {
    n = ::recvmmsg(fd_, s.headers.get(), static_cast<unsigned>(s.slots), flags, nullptr);
  } while (n < 0 && errno == EINTR);
  if (n < 0) return (errno == EAGAIN || errno == EWOULDBLOCK) ? 0 : -errno;
  const uint64_t now = MonotonicNowNs();
  for (int k = 0; k < n; ++k) {
    const size_t i = static_cast<size_t>(k);
    msghdr& m = s.headers[i].msg_hdr;
    ReceivedDatagram& d = s.out[i];
    const size_t length = s.headers[i].msg_len < s.slot_capacity ? s.headers[i].msg_len : s.slot_capacity;
    d.bytes = {s.slab.get() + i * s.stride, length};
    d.sender = Endpoint::FromSockaddr(static_cast<const sockaddr*>(m.msg_name), m.msg_namelen);
    d.truncated = (m.msg_flags & MSG_TRUNC) != 0;
    d.receive_time_ns = now;
    d.kernel_realtime_ns = 0;
    for (cmsghdr* c = CMSG_FIRSTHDR(&m); c != nullptr; c = CMSG_NXTHDR(&m, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        d.kernel_realtime_ns = static_cast<uint64_t>(ts.tv_sec) * 1'000'000'000ull + static_cast<uint64_t>(ts.tv_nsec);
      }
    }
  }
  s.count = static_cast<size_t>(n);
  return n;
}

SendResult UdpSocket::Send(SendBatch& batch) {
  SendBatch::Storage& s = *batch.storage_;
  SendResult result;
  size_t next = 0;
  while (next < s.count) {
    const int n = ::sendmmsg(fd_, s.headers.get() + next, static_cast<unsigned>(s.count - next), MSG_DONTWAIT);
    if (n > 0) {
      for (size_t k = next; k < next + static_cast<size_t>(n); ++k) s.sent[k] = true;
      result.sent += static_cast<size_t>(n);
      next += static_cast<size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    result.error = n < 0 ? errno : EIO;
    if (IsBackpressure(result.error)) break;
    // The error belongs to datagram `next` alone (a bad destination, a datagram too large, an ICMP error
    // queued on a connected socket); the ones after it still go.
    ++next;
  }
  result.not_sent = s.count - result.sent;
  return result;
}

int UdpSocket::SendTo(std::span<const uint8_t> payload, const Endpoint& destination, std::span<const uint8_t> trailer) {
  // sendmsg only reads the payload and the address; iovec and msghdr are just not const-qualified.
  iovec iov[2] = {{const_cast<uint8_t*>(payload.data()), payload.size()},
                  {const_cast<uint8_t*>(trailer.data()), trailer.size()}};
  msghdr m{};
  m.msg_name = destination.valid() ? const_cast<sockaddr*>(destination.sockaddr_ptr()) : nullptr;
  m.msg_namelen = destination.valid() ? destination.sockaddr_length() : 0;
  m.msg_iov = iov;
  m.msg_iovlen = trailer.empty() ? 1 : 2;
  ssize_t n;
  do {
    n = ::sendmsg(fd_, &m, 0);
  } while (n < 0 && errno == EINTR);
  return n < 0 ? -errno : 0;
}

int UdpSocket::Send(std::span<const uint8_t> payload, std::span<const uint8_t> trailer) {
  return SendTo(payload, Endpoint(), trailer);
}

}  // namespace animera::net
