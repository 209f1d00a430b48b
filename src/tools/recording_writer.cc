// SPDX-License-Identifier: MIT
#include <fcntl.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <optional>
#include <utility>

#include "net/udp_socket.h"
#include "tools/recording.h"
#include "tools/recording_layout.h"

namespace animera::tools {
namespace {

using namespace recording_layout;

uint64_t RealtimeNowNs() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<uint64_t>(ts.tv_sec) * 1'000'000'000ull + static_cast<uint64_t>(ts.tv_nsec);
}

// Writes all of `bytes`, continuing after short writes; returns how many went and the errno that
// stopped it (0 when all went).
std::pair<size_t, int> WriteAll(int fd, const uint8_t* bytes, size_t size) {
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd, bytes + done, size - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return {done, errno};
    }
    if (n == 0) return {done, EIO};
    done += static_cast<size_t>(n);
  }
  return {done, 0};
}

}  // namespace

// --- RecordingWriter --------------------------------------------------------------------------------

struct RecordingWriter::State {
  std::string path;
  int fd = -1;
  std::unique_ptr<uint8_t[]> buffer;
  size_t capacity = 0, used = 0;
  uint64_t flush_interval_ns = 0;
  uint64_t oldest_ns = 0;  // when the first buffered record was appended
  uint64_t records = 0, buffered_records = 0, records_written = 0;
  uint64_t file_bytes = 0;  // taken by write(2)
  std::optional<Error> failure;
  std::optional<Status> closed;

  ~State() {
    if (fd >= 0) ::close(fd);
  }

  Status Fail(Error error) {
    failure = std::move(error);
    return *failure;
  }

  Status WriteBuffer() {
    if (failure) return *failure;
    if (used == 0) return Ok{};
    const auto [done, error] = WriteAll(fd, buffer.get(), used);
    if (error == 0) {
      file_bytes += used;
      records_written += buffered_records;
      used = 0;
      buffered_records = 0;
      return Ok{};
    }
    // Keep what is whole: walk the records we buffered and cut the file after the last one that made it.
    size_t boundary = 0;
    uint64_t whole = 0;
    while (boundary + kRecordHeaderSize <= done) {
      const size_t next = boundary + kRecordHeaderSize + Get32(buffer.get() + boundary + 4);
      if (next > done) break;
      boundary = next;
      ++whole;
    }
    std::string cut;
    if (boundary != done && ::ftruncate(fd, static_cast<off_t>(file_bytes + boundary)) != 0) {
      cut = " (and cutting off the partial record failed: " + net::ErrnoText(errno) + ")";
    }
    file_bytes += boundary;
    records_written += whole;
    return Fail(MakeError(path + ": cannot write: " + net::ErrnoText(error) + "; the file keeps the first " +
                          std::to_string(records_written) + " records (" + std::to_string(file_bytes) +
                          " bytes), the " + std::to_string(records - records_written) + " after them are lost" + cut));
  }
};

RecordingWriter::RecordingWriter(std::unique_ptr<State> state) : state_(std::move(state)) {}
RecordingWriter::RecordingWriter(RecordingWriter&&) noexcept = default;
RecordingWriter& RecordingWriter::operator=(RecordingWriter&& other) noexcept {
  if (this != &other) {
    if (state_) (void)Close();
    state_ = std::move(other.state_);
  }
  return *this;
}
RecordingWriter::~RecordingWriter() {
  if (state_) (void)Close();
}

Result<RecordingWriter> RecordingWriter::Create(const std::string& path, std::string_view description,
                                                const RecordingWriterOptions& options) {
  if (description.size() > kMaxDescription) {
    return MakeError(path + ": the description takes " + std::to_string(description.size()) + " bytes; at most " +
                     std::to_string(kMaxDescription) + " fit in the header");
  }
  auto s = std::make_unique<State>();
  s->path = path;
  s->capacity = std::max(options.buffer_bytes, kMaxRecordSize);
  s->buffer = std::make_unique_for_overwrite<uint8_t[]>(s->capacity);
  s->flush_interval_ns = options.flush_interval_ns;
  s->fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (s->fd < 0) return MakeError(path + ": cannot create: " + net::ErrnoText(errno));

  // The header goes out at once, so even a recorder killed before its first record leaves a file
  // that reads as an empty recording.
  const size_t header_size = kFixedHeader + description.size() + kHeaderCrc;
  uint8_t* h = s->buffer.get();
  std::memcpy(h, kRecordingMagic, 8);
  Put16(h + 8, kRecordingVersion);
  Put16(h + 10, 0);
  Put32(h + 12, static_cast<uint32_t>(header_size));
  Put64(h + 16, RealtimeNowNs());
  Put64(h + 24, net::MonotonicNowNs());
  Put32(h + 32, static_cast<uint32_t>(description.size()));
  std::memcpy(h + kFixedHeader, description.data(), description.size());
  Put32(h + kFixedHeader + description.size(), Crc32({h, kFixedHeader + description.size()}));
  if (const auto [done, error] = WriteAll(s->fd, h, header_size); error != 0) {
    return MakeError(path + ": cannot write the recording header: " + net::ErrnoText(error));
  }
  s->file_bytes = header_size;
  return RecordingWriter(std::move(s));
}

Status RecordingWriter::Append(std::span<const uint8_t> payload, uint64_t arrival_ns) {
  State& s = *state_;
  if (s.failure) return *s.failure;
  if (s.closed) return MakeError(s.path + ": the recording is closed");
  if (payload.size() > kMaxPayload) {
    return MakeError(s.path + ": a record of " + std::to_string(payload.size()) + " bytes; at most " +
                     std::to_string(kMaxPayload) + " (one datagram) are recorded");
  }
  const size_t size = kRecordHeaderSize + payload.size();
  if (s.used + size > s.capacity) {
    if (Status w = s.WriteBuffer(); !w) return w;
  }
  const uint64_t now = net::MonotonicNowNs();
  if (s.used == 0) s.oldest_ns = now;
  uint8_t* r = s.buffer.get() + s.used;
  std::memcpy(r, kRecordMarker, 4);
  Put32(r + 4, static_cast<uint32_t>(payload.size()));
  Put64(r + 8, arrival_ns);
  if (!payload.empty()) std::memcpy(r + kRecordHeaderSize, payload.data(), payload.size());
  Put32(r + 16, Crc32(payload, Crc32({r + 4, 12})));
  s.used += size;
  ++s.records;
  ++s.buffered_records;
  if (now - s.oldest_ns >= s.flush_interval_ns) return s.WriteBuffer();
  return Ok{};
}

Status RecordingWriter::FlushIfDue(uint64_t now_ns) {
  State& s = *state_;
  if (s.failure) return *s.failure;
  if (s.used == 0 || s.closed || now_ns - s.oldest_ns < s.flush_interval_ns) return Ok{};
  return s.WriteBuffer();
}

Status RecordingWriter::Flush() {
  State& s = *state_;
  if (s.closed) return s.failure ? Status(*s.failure) : Status(Ok{});
  return s.WriteBuffer();
}

Status RecordingWriter::Close() {
  State& s = *state_;
  if (s.closed) return *s.closed;
  Status result = s.WriteBuffer();
  // fsync so a recording reported as written survives a power cut; devices and pipes cannot.
  if (result && ::fsync(s.fd) != 0 && errno != EINVAL && errno != EROFS) {
    result = MakeError(s.path + ": fsync: " + net::ErrnoText(errno));
  }
  if (::close(s.fd) != 0 && result) result = MakeError(s.path + ": close: " + net::ErrnoText(errno));
  s.fd = -1;
  s.closed = result;
  return result;
}

const std::string& RecordingWriter::path() const { return state_->path; }
uint64_t RecordingWriter::records() const { return state_->records; }
uint64_t RecordingWriter::bytes() const { return state_->file_bytes + (state_->failure ? 0 : state_->used); }
uint64_t RecordingWriter::records_written() const { return state_->records_written; }
size_t RecordingWriter::buffer_capacity() const { return state_->capacity; }
size_t RecordingWriter::buffered_bytes() const { return state_->used; }
uint64_t RecordingWriter::next_flush_ns() const {
  return state_->used == 0 ? UINT64_MAX : state_->oldest_ns + state_->flush_interval_ns;
}
bool RecordingWriter::failed() const { return state_->failure.has_value(); }

}  // namespace animera::tools
