// SPDX-License-Identifier: MIT
#include "tools/recording.h"

#include <fcntl.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <optional>
#include <utility>

#include "base/text_reader.h"
#include "net/udp_socket.h"
#include "tools/recording_layout.h"

namespace animera::tools {
namespace {

using namespace recording_layout;

// Large enough for two whole records, so a record never straddles a refill twice.
constexpr size_t kReaderWindow = 256 * 1024;

constexpr std::array<uint32_t, 256> MakeCrcTable() {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}
constexpr std::array<uint32_t, 256> kCrcTable = MakeCrcTable();

// The start of a file, for "not a recording" messages.
constexpr QuoteStyle kFileStart{.quote = '"', .most = 16, .trim = false, .escape = true};

std::string HexBytes(const uint8_t* p, size_t n) {
  std::string out;
  for (size_t i = 0; i < n; ++i) {
    char hex[4];
    std::snprintf(hex, sizeof hex, "%s%02x", i ? " " : "", p[i]);
    out += hex;
  }
  return out;
}

enum class Check { kOk, kCut, kBadMarker, kTooLarge, kBadChecksum };

// Checks the record starting at `p`, of which `available` bytes are at hand (fewer than it needs
// only when the file ends there). `size` gets the payload size once it has been read.
Check CheckRecord(const uint8_t* p, size_t available, uint32_t& size) {
  size = 0;
  if (std::memcmp(p, kRecordMarker, std::min<size_t>(available, 4)) != 0) return Check::kBadMarker;
  if (available < kRecordHeaderSize) return Check::kCut;
  size = Get32(p + 4);
  if (size > kMaxPayload) return Check::kTooLarge;
  if (available < kRecordHeaderSize + size) return Check::kCut;
  const uint32_t crc = Crc32({p + kRecordHeaderSize, size}, Crc32({p + 4, 12}));
  return crc == Get32(p + 16) ? Check::kOk : Check::kBadChecksum;
}

}  // namespace

uint32_t Crc32(std::span<const uint8_t> bytes, uint32_t crc) {
  crc = ~crc;
  for (const uint8_t b : bytes) crc = kCrcTable[(crc ^ b) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

// --- RecordingReader --------------------------------------------------------------------------------

struct RecordingReader::State {
  enum class Mode { kReading, kDamaged, kDone };

  std::string path;
  int fd = -1;
  // Not zeroed (both are written before they are read): an Open costs no more than its reads.
  std::unique_ptr<uint8_t[]> window = std::make_unique_for_overwrite<uint8_t[]>(kReaderWindow);
  // Records sit at any byte offset in the window; FlatBuffers needs its buffers aligned, so each
  // payload is copied here first.
  struct alignas(16) PayloadBuffer {
    uint8_t bytes[kMaxPayload];
  };
  std::unique_ptr<PayloadBuffer> payload = std::make_unique_for_overwrite<PayloadBuffer>();
  uint64_t start = 0;  // file offset of window[0]
  size_t filled = 0;
  uint64_t pos = 0;
  bool eof = false;
  int read_error = 0;
  RecordingInfo info;
  Mode mode = Mode::kReading;
  uint64_t next_index = 0, records_read = 0, payload_bytes = 0;
  uint64_t damaged_offset = 0;
  std::string problem;

  ~State() {
    if (fd >= 0) ::close(fd);
  }

  size_t Available() const { return static_cast<size_t>(start + filled - pos); }
  const uint8_t* At() const { return window.get() + (pos - start); }

  // Makes `n` bytes (at most the window) available from `pos`, unless the file ends first; returns
  // how many are.
  size_t Ensure(size_t n) {
    if (Available() >= n || eof || read_error) return Available();
    const size_t offset = static_cast<size_t>(pos - start);
    std::memmove(window.get(), window.get() + offset, filled - offset);
    filled -= offset;
    start = pos;
    while (filled < n && !eof) {
      const ssize_t r = ::read(fd, window.get() + filled, kReaderWindow - filled);
      if (r < 0) {
        if (errno == EINTR) continue;
        read_error = errno;
        break;
      }
      if (r == 0) eof = true;
      filled += static_cast<size_t>(r);
    }
    return Available();
  }

  std::string Here(uint64_t index, uint64_t offset) const {
    return path + ": record " + std::to_string(index) + " at byte " + std::to_string(offset);
  }

  ReadResult ReadError() {
    mode = Mode::kDone;
    problem = path + ": read error at byte " + std::to_string(start + filled) + ": " + net::ErrnoText(read_error) +
              "; " + std::to_string(records_read) + " whole records read before it";
    return ReadResult::kError;
  }

  ReadResult Damaged(std::string what) {
    mode = Mode::kDamaged;
    damaged_offset = pos;
    problem = Here(next_index, pos) + ": " + what;
    return ReadResult::kDamaged;
  }

  // Whether a whole record starts anywhere in the `n` bytes at `p` (all of the file that is left).
  static bool WholeRecordIn(const uint8_t* p, size_t n) {
    for (size_t i = 0; i < n; ++i) {
      const void* found = std::memchr(p + i, kRecordMarker[0], n - i);
      if (found == nullptr) return false;
      i = static_cast<size_t>(static_cast<const uint8_t*>(found) - p);
      uint32_t size = 0;
      if (CheckRecord(p + i, n - i, size) == Check::kOk) return true;
    }
    return false;
  }
};

RecordingReader::RecordingReader(std::unique_ptr<State> state) : state_(std::move(state)) {}
RecordingReader::RecordingReader(RecordingReader&&) noexcept = default;
RecordingReader& RecordingReader::operator=(RecordingReader&&) noexcept = default;
RecordingReader::~RecordingReader() = default;

Result<RecordingReader> RecordingReader::Open(const std::string& path) {
  auto s = std::make_unique<State>();
  s->path = path;
  s->fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (s->fd < 0) return MakeError(path + ": cannot open: " + net::ErrnoText(errno));
  const auto read_failed = [&] { return MakeError(path + ": cannot read: " + net::ErrnoText(s->read_error)); };

  size_t available = s->Ensure(kFixedHeader);
  if (s->read_error) return read_failed();
  const uint8_t* h = s->At();
  if (available == 0) return MakeError(path + ": not an AnimeraMera recording (the file is empty)");
  if (std::memcmp(h, kRecordingMagic, std::min<size_t>(available, 8)) != 0) {
    const std::string_view start(reinterpret_cast<const char*>(h), available);
    return MakeError(path + ": not an AnimeraMera recording (starts with " + Quoted(start, kFileStart) + ")");
  }
  const auto cut_short = [&](size_t needed) {
    return MakeError(path + ": the recording header is cut short (" + std::to_string(s->Available()) + " of " +
                     std::to_string(needed) + " bytes)");
  };
  if (available < kFixedHeader) return cut_short(kFixedHeader + kHeaderCrc);
  RecordingInfo& info = s->info;
  info.version = Get16(h + 8);
  if (info.version != kRecordingVersion) {
    return MakeError(path + ": recording format version " + std::to_string(info.version) +
                     "; this program reads version " + std::to_string(kRecordingVersion));
  }
  const uint32_t header_size = Get32(h + 12), description_size = Get32(h + 32);
  if (description_size > kMaxDescription || header_size != kFixedHeader + description_size + kHeaderCrc) {
    return MakeError(path + ": the recording header is damaged (header size " + std::to_string(header_size) +
                     ", description size " + std::to_string(description_size) + ")");
  }
  available = s->Ensure(header_size);
  if (s->read_error) return read_failed();
  h = s->At();
  if (available < header_size) return cut_short(header_size);
  if (Crc32({h, header_size - kHeaderCrc}) != Get32(h + header_size - kHeaderCrc)) {
    return MakeError(path + ": the recording header is damaged (checksum mismatch)");
  }
  info.created_realtime_ns = Get64(h + 16);
  info.created_monotonic_ns = Get64(h + 24);
  info.description.assign(reinterpret_cast<const char*>(h + kFixedHeader), description_size);
  info.header_size = header_size;
  s->pos = header_size;
  return RecordingReader(std::move(s));
}

const RecordingInfo& RecordingReader::info() const { return state_->info; }
const std::string& RecordingReader::problem() const { return state_->problem; }
uint64_t RecordingReader::records_read() const { return state_->records_read; }
uint64_t RecordingReader::position() const { return state_->pos; }

ReadResult RecordingReader::Next(Record& record) {
  State& s = *state_;
  if (s.mode == State::Mode::kDone) return ReadResult::kEnd;
  if (s.mode == State::Mode::kDamaged) return ReadResult::kDamaged;
  size_t available = s.Ensure(kRecordHeaderSize);
  if (s.read_error) return s.ReadError();
  if (available == 0) {
    s.mode = State::Mode::kDone;
    return ReadResult::kEnd;
  }
  if (available >= kRecordHeaderSize && std::memcmp(s.At(), kRecordMarker, 4) == 0) {
    const uint32_t declared = Get32(s.At() + 4);
    if (declared <= kMaxPayload) available = s.Ensure(kRecordHeaderSize + declared);
    if (s.read_error) return s.ReadError();
  }
  uint32_t size = 0;
  switch (CheckRecord(s.At(), available, size)) {
    case Check::kOk:
      break;
    case Check::kBadMarker:
      return s.Damaged("no record marker (found " + HexBytes(s.At(), std::min<size_t>(available, 4)) + ")");
    case Check::kTooLarge:
      return s.Damaged("payload size " + std::to_string(size) + " is over the limit of " + std::to_string(kMaxPayload) +
                       " bytes");
    case Check::kBadChecksum:
      return s.Damaged("checksum mismatch");
    case Check::kCut: {
      // The file ends inside this record. If a whole record still follows, its size was damaged;
      // otherwise the recorder stopped mid-record.
      if (State::WholeRecordIn(s.At() + 1, available - 1)) {
        return s.Damaged("its size of " + std::to_string(size) + " bytes runs past the end of the file");
      }
      const std::string has = available < kRecordHeaderSize
                                  ? std::to_string(available) + " bytes of its " + std::to_string(kRecordHeaderSize) +
                                        "-byte record header"
                                  : std::to_string(available) + " of its " + std::to_string(kRecordHeaderSize + size) +
                                        " bytes";
      s.problem = s.path + ": the file is cut short at byte " + std::to_string(s.pos + available) + ": " +
                  "record " + std::to_string(s.next_index) + " at byte " + std::to_string(s.pos) + " has " + has +
                  "; recovered " + std::to_string(s.records_read) + " whole records (" + std::to_string(s.payload_bytes) +
                  " bytes of datagrams)";
      s.mode = State::Mode::kDone;
      return ReadResult::kTruncated;
    }
  }
  record.index = s.next_index++;
  record.offset = s.pos;
  record.arrival_ns = Get64(s.At() + 8);
  if (size != 0) std::memcpy(s.payload->bytes, s.At() + kRecordHeaderSize, size);
  record.payload = {s.payload->bytes, size};
  s.pos += kRecordHeaderSize + size;
  ++s.records_read;
  s.payload_bytes += size;
  return ReadResult::kRecord;
}

RecordingReader::Resynchronisation RecordingReader::Resync() {
  State& s = *state_;
  Resynchronisation out;
  if (s.mode != State::Mode::kDamaged) return out;
  const uint64_t damaged_index = s.next_index;
  s.pos = s.damaged_offset + 1;
  for (;;) {
    const size_t available = s.Ensure(kMaxRecordSize);
    if (s.read_error) {
      (void)s.ReadError();
      out.skipped = s.pos - s.damaged_offset;
      out.resumed_at = s.pos;
      out.message = s.problem;
      return out;
    }
    if (available == 0) break;
    const void* found = std::memchr(s.At(), kRecordMarker[0], available);
    if (found == nullptr) {
      s.pos += available;
      continue;
    }
    s.pos += static_cast<uint64_t>(static_cast<const uint8_t*>(found) - s.At());
    uint32_t size = 0;
    if (CheckRecord(s.At(), s.Ensure(kMaxRecordSize), size) == Check::kOk) {
      s.mode = State::Mode::kReading;
      s.next_index = damaged_index + 1;
      out.found = true;
      out.skipped = s.pos - s.damaged_offset;
      out.resumed_at = s.pos;
      out.message = s.path + ": skipped " + std::to_string(out.skipped) + " bytes (byte " +
                    std::to_string(s.damaged_offset) + " to " + std::to_string(s.pos) + ") after damaged record " +
                    std::to_string(damaged_index) + "; reading on at record " + std::to_string(s.next_index);
      return out;
    }
    ++s.pos;
  }
  s.mode = State::Mode::kDone;
  out.skipped = s.pos - s.damaged_offset;
  out.resumed_at = s.pos;
  out.message = s.path + ": skipped " + std::to_string(out.skipped) + " bytes (byte " + std::to_string(s.damaged_offset) +
                " to the end of the file at " + std::to_string(s.pos) + "): no whole record after damaged record " +
                std::to_string(damaged_index);
  return out;
}

}  // namespace animera::tools
