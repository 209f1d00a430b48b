// SPDX-License-Identifier: MIT
//
// UDP sockets with batched system calls (recvmmsg / sendmmsg), plain POSIX on Linux. The hot path never
// allocates and never throws: Receive and Send return counts and negative errno values, which the
// caller turns into counted drop reasons. Set-up (Bind, Connect) returns a Result whose message names
// the endpoint and the system error.
//
// Clocks: every receive timestamp a caller sees is CLOCK_MONOTONIC, the clock the wire protocol's
// times use. The kernel's own per-datagram stamp (SO_TIMESTAMPNS) is CLOCK_REALTIME and is passed on
// separately, unconverted, for callers that want to measure time spent queued in the socket.
#pragma once

#include <sys/socket.h>
#include <time.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "base/result.h"
#include "net/endpoint.h"

namespace animera::net {

// The index of the network interface named `name` ("eth0"); an error naming it when there is none.
Result<unsigned> InterfaceIndex(const std::string& name);

// Nanoseconds of CLOCK_MONOTONIC.
uint64_t MonotonicNowNs();
// The system's text for an errno value, given as the positive errno or as the negative value the calls
// below return ("Connection refused"). Thread-safe, unlike strerror.
std::string ErrnoText(int error);

struct SocketOptions {
  int receive_buffer_bytes = 0;  // SO_RCVBUF when > 0 (the kernel doubles it and caps it at rmem_max)
  int send_buffer_bytes = 0;     // SO_SNDBUF when > 0 (capped at wmem_max)
  bool nonblocking = true;       // O_NONBLOCK; Receive and Send(SendBatch&) never block either way
  bool kernel_timestamps = true; // SO_TIMESTAMPNS: ReceivedDatagram::kernel_realtime_ns
  bool reuse_address = false;    // SO_REUSEADDR: other sockets on this machine may bind the port too (multicast)
};

// One received datagram, valid until the next Receive into the same batch.
struct ReceivedDatagram {
  std::span<const uint8_t> bytes;    // the payload (possibly cut to the slot capacity); may be empty
  Endpoint sender;
  bool truncated = false;            // MSG_TRUNC: the datagram was larger than the slot and was cut
  uint64_t receive_time_ns = 0;      // CLOCK_MONOTONIC read right after recvmmsg returned; the same for
                                     // every datagram of one Receive call
  uint64_t kernel_realtime_ns = 0;   // the kernel's CLOCK_REALTIME arrival stamp; 0 when absent
};

// CLOCK_REALTIME minus CLOCK_MONOTONIC now, read as closely together as the calls allow: converts the
// kernel's realtime arrival stamps to monotonic time. A realtime read between two monotonic ones, tried
// up to kOffsetReads times, keeping the narrowest pair: a preemption inside one try would otherwise move
// every arrival converted with it by half its length (seen: 4 us on a loaded machine, an arrival before
// the server's send stamp). `read` (nanoseconds of a clock) is for tests.
using ClockRead = int64_t (*)(clockid_t clock);
inline constexpr int kOffsetReads = 8;
int64_t RealtimeMinusMonotonicNs(ClockRead read = nullptr);

// A datagram's arrival on CLOCK_MONOTONIC: the kernel's own stamp when it has one, so each datagram of a
// batch keeps its own time and the reader's wake-up delay is left out; else receive_time_ns. Never later
// than receive_time_ns, so a wall-clock step between stamp and read cannot put an arrival in the future.
uint64_t ArrivalMonotonicNs(const ReceivedDatagram& d, int64_t realtime_minus_monotonic_ns);

// N receive slots allocated once at construction: each a 64-byte aligned buffer of `slot_capacity`
// bytes, with its address and control-message space. Receive fills slots 0..size()-1.
class ReceiveBatch {
 public:
  static constexpr size_t kDefaultSlotCapacity = 64 * 1024;

  explicit ReceiveBatch(size_t slots, size_t slot_capacity = kDefaultSlotCapacity);
  ~ReceiveBatch();
  ReceiveBatch(ReceiveBatch&&) noexcept;
  ReceiveBatch& operator=(ReceiveBatch&&) noexcept;
  ReceiveBatch(const ReceiveBatch&) = delete;
  ReceiveBatch& operator=(const ReceiveBatch&) = delete;

  size_t capacity() const;       // slots
  size_t slot_capacity() const;  // bytes per slot
  size_t size() const;           // datagrams filled by the last Receive
  const ReceivedDatagram& operator[](size_t i) const;  // i < size()
  std::span<const ReceivedDatagram> datagrams() const;

 private:
  friend class UdpSocket;
  struct Storage;
  std::unique_ptr<Storage> storage_;
};

// Up to N outgoing datagrams: each a pointer, a length and a destination. Payloads are not copied; they
// must stay alive and unchanged until Send returns.
class SendBatch {
 public:
  explicit SendBatch(size_t capacity);
  ~SendBatch();
  SendBatch(SendBatch&&) noexcept;
  SendBatch& operator=(SendBatch&&) noexcept;
  SendBatch(const SendBatch&) = delete;
  SendBatch& operator=(const SendBatch&) = delete;

  // False (and nothing added) when the batch is full. An empty destination (Endpoint()) means the
  // connected peer. A trailer is sent right after the payload, in the same datagram (a second iovec, so
  // bytes shared by many datagrams need not be copied to append something).
  bool Add(std::span<const uint8_t> payload, const Endpoint& destination, std::span<const uint8_t> trailer = {});
  void Clear();
  size_t size() const;
  size_t capacity() const;
  bool full() const { return size() == capacity(); }
  // After UdpSocket::Send: whether the kernel took datagram i (a refused one in the middle leaves the
  // ones after it sent, so a count alone cannot say which).
  bool sent(size_t i) const;

 private:
  friend class UdpSocket;
  struct Storage;
  std::unique_ptr<Storage> storage_;
};

struct SendResult {
  size_t sent = 0;      // datagrams the kernel accepted
  size_t not_sent = 0;  // the rest of the batch, refused or skipped: the caller counts them
  int error = 0;        // the last errno seen (EAGAIN, ENOBUFS, EMSGSIZE...); 0 when all were sent
};

// A move-only UDP socket; the destructor closes it.
class UdpSocket {
 public:
  UdpSocket() = default;  // no socket: fd() is -1
  ~UdpSocket();
  UdpSocket(UdpSocket&& other) noexcept;
  UdpSocket& operator=(UdpSocket&& other) noexcept;
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  // A socket of the endpoint's family bound to it (port 0: an ephemeral port, see LocalEndpoint).
  // An IPv6 socket keeps the system's IPV6_V6ONLY default. Errors name the endpoint and the cause.
  static Result<UdpSocket> Bind(const Endpoint& local, const SocketOptions& options = {});

  // Joins the multicast group `group` (its port is ignored; IPv4 or IPv6, of the socket's family) on
  // the interface named `interface`, or, when it is empty, on every interface that is up and has an
  // address of the group's family (loopback included), so the group's datagrams to the bound port
  // arrive here. Fails when no interface takes the membership.
  Status JoinGroup(const Endpoint& group, const std::string& interface = {});
  // For sending to multicast groups: at most `ttl` router hops (IP_MULTICAST_TTL, IPV6_MULTICAST_HOPS),
  // out of interface `interface_index` (0: the route's), and looped back to this host's own members.
  Status SetMulticastSending(int family, uint8_t ttl, unsigned interface_index);

  // Fixes the peer: Send(span) goes there and the kernel delivers only the peer's datagrams. Errors
  // (asynchronous ICMP ones included, such as ECONNREFUSED) are then reported by the calls that follow.
  Status Connect(const Endpoint& peer);

  int fd() const { return fd_; }
  bool is_open() const { return fd_ >= 0; }
  // The bound address as the kernel reports it, with the real port after binding port 0.
  Endpoint LocalEndpoint() const;

  // Fills `batch` with up to capacity() datagrams using one recvmmsg(MSG_DONTWAIT): returns how many
  // (0 when none is waiting: EAGAIN) or a negative errno. Never blocks, never allocates.
  int Receive(ReceiveBatch& batch);
  // The same, but waiting for the first datagram (recvmmsg with MSG_WAITFORONE): one system call both
  // waits and receives. The socket must be blocking (SetBlocking(true)); the wait ends after the
  // receive timeout with 0. Never allocates.
  int ReceiveWaiting(ReceiveBatch& batch);
  // O_NONBLOCK off or on; and SO_RCVTIMEO, the longest a blocking receive waits (0: forever).
  Status SetBlocking(bool blocking);
  Status SetReceiveTimeout(uint64_t timeout_ns);

  // Sends the whole batch with sendmmsg(MSG_DONTWAIT), calling again until every datagram went or the
  // kernel refused. EAGAIN and ENOBUFS stop the batch: the rest are reported as not sent (never
  // queued; the next pose replaces them). Any other error skips only the datagram it belongs to.
  // The batch is left as it was; Clear() it to reuse.
  SendResult Send(SendBatch& batch);

  // One datagram, the trailer's bytes right after the payload's: 0 or a negative errno. Blocks only when
  // the socket is blocking and its buffer full.
  int SendTo(std::span<const uint8_t> payload, const Endpoint& destination, std::span<const uint8_t> trailer = {});
  // One datagram to the connected peer: 0 or a negative errno.
  int Send(std::span<const uint8_t> payload, std::span<const uint8_t> trailer = {});

  void Close();

 private:
  explicit UdpSocket(int fd) : fd_(fd) {}
  int ReceiveWith(ReceiveBatch& batch, int flags);
  int fd_ = -1;
};

}  // namespace animera::net
