// SPDX-License-Identifier: MIT
//
// The recording file (docs/tools.md): what `animera record` writes and `replay` and `dump` read. One
// record per datagram, exactly as it arrived, with its arrival time. Little-endian, no padding:
//
//   header  magic "ANIMREC\n" (8 bytes), version u16 (= 1), flags u16 (= 0), header_size u32 (the
//           whole header, CRC included: 40 + description_size), created_realtime_ns u64
//           (CLOCK_REALTIME), created_monotonic_ns u64 (CLOCK_MONOTONIC at the same instant),
//           description_size u32, description (UTF-8 text), header_crc u32 (CRC-32 of every header
//           byte before it)
//   record  marker 89 52 45 43 ("\x89REC"), payload_size u32 (at most kMaxPayload), arrival_ns u64
//           (CLOCK_MONOTONIC of the recording host), crc u32 (CRC-32 of payload_size, arrival_ns and
//           the payload, in that order), then payload_size bytes
//
// The writer keeps one fixed buffer and the reader one fixed window, so neither's memory grows with
// the file. Records are numbered from 0; positions are byte offsets from the start of the file.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "base/result.h"

namespace animera::tools {

inline constexpr char kRecordingMagic[8] = {'A', 'N', 'I', 'M', 'R', 'E', 'C', '\n'};
inline constexpr uint16_t kRecordingVersion = 1;
inline constexpr uint8_t kRecordMarker[4] = {0x89, 'R', 'E', 'C'};
inline constexpr size_t kRecordHeaderSize = 20;                        // marker, size, time, crc
inline constexpr size_t kMaxPayload = 65507;                           // kMaxDatagram
inline constexpr size_t kMaxRecordSize = kRecordHeaderSize + kMaxPayload;
inline constexpr size_t kMaxDescription = 64 * 1024;

// CRC-32 as zlib computes it (IEEE polynomial, reflected): Crc32("123456789") == 0xCBF43926. Pass a
// previous result as `crc` to continue over more bytes.
uint32_t Crc32(std::span<const uint8_t> bytes, uint32_t crc = 0);

struct RecordingWriterOptions {
  // The one buffer, allocated at Create and never grown; at least kMaxRecordSize is used.
  size_t buffer_bytes = 1 << 20;
  // Buffered records are written at the latest this long after the oldest of them was appended (by
  // Append or FlushIfDue), so a killed recorder loses at most this much.
  uint64_t flush_interval_ns = 100'000'000;
};

// Appends records to a new recording file. Not thread-safe. Append and FlushIfDue allocate nothing
// and block only in write(2); Close fsyncs.
//
// Errors name the file. After a failed write the writer is failed: the file is cut back to its last
// whole record, the message says how many records (and bytes) it keeps, and every later call returns
// the same error.
class RecordingWriter {
 public:
  // Creates (or truncates) `path` and writes the header. The description says what is recorded, e.g.
  // "listen 127.0.0.1:47800"; at most kMaxDescription bytes.
  static Result<RecordingWriter> Create(const std::string& path, std::string_view description,
                                        const RecordingWriterOptions& options = {});

  RecordingWriter(RecordingWriter&&) noexcept;
  RecordingWriter& operator=(RecordingWriter&&) noexcept;
  ~RecordingWriter();  // Close(), its error ignored

  // One record. A payload over kMaxPayload is refused (nothing written; the writer stays usable).
  // Writes the buffer first when the record would not fit, and after when the flush interval is due.
  Status Append(std::span<const uint8_t> payload, uint64_t arrival_ns);
  // Writes the buffer when it holds a record older than the flush interval (`now_ns`: CLOCK_MONOTONIC).
  Status FlushIfDue(uint64_t now_ns);
  Status Flush();
  // Flush, fsync and close. Further calls return the first result.
  Status Close();

  const std::string& path() const;
  uint64_t records() const;          // appended so far
  uint64_t bytes() const;            // the file's size once everything appended is written (failed: its size)
  uint64_t records_written() const;  // records write(2) has taken (in the file, if not yet on disk)
  size_t buffer_capacity() const;
  size_t buffered_bytes() const;
  // When FlushIfDue will next write (CLOCK_MONOTONIC ns); UINT64_MAX while nothing is buffered.
  uint64_t next_flush_ns() const;
  bool failed() const;

 private:
  struct State;
  explicit RecordingWriter(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

// The header of an open recording.
struct RecordingInfo {
  uint16_t version = 0;
  uint64_t created_realtime_ns = 0;
  uint64_t created_monotonic_ns = 0;
  std::string description;
  uint64_t header_size = 0;  // the first record's offset
};

struct Record {
  uint64_t index = 0;   // from 0; a damaged stretch skipped by Resync counts as one record
  uint64_t offset = 0;  // of the record's marker
  uint64_t arrival_ns = 0;
  std::span<const uint8_t> payload;  // 16-byte aligned; valid until the next call on the reader
};

enum class ReadResult {
  kRecord,     // `record` is filled in
  kEnd,        // the file ends after a whole record
  kTruncated,  // the file ends inside a record: cut short (a recorder killed mid-write); then kEnd
  kDamaged,    // the record at the reading position does not check out; Resync() to read on
  kError,      // the system refused to read; then kEnd
};

// Reads a recording front to back through one fixed window (a few hundred KiB however large the
// file). Not thread-safe.
class RecordingReader {
 public:
  // Fails, naming the file, when it cannot be opened, is not a recording ("FILE: not an AnimeraMera
  // recording (starts with "HIERARCHY\nROOT ...")"), has a version this reader does not know, or a
  // header that is cut short or damaged.
  static Result<RecordingReader> Open(const std::string& path);

  RecordingReader(RecordingReader&&) noexcept;
  RecordingReader& operator=(RecordingReader&&) noexcept;
  ~RecordingReader();

  const RecordingInfo& info() const;

  // The next record. After kTruncated, kDamaged or kError, problem() says what and where:
  //   "FILE: record 1234 at byte 567890: checksum mismatch"
  //   "FILE: cut short at byte 567890: record 1234 has 100 of its 1048 bytes; 1234 whole records
  //    (567890 bytes) recovered"
  // A damaged record stays the answer until Resync().
  ReadResult Next(Record& record);
  const std::string& problem() const;

  struct Resynchronisation {
    bool found = false;     // a whole record follows; Next() returns it
    uint64_t skipped = 0;   // bytes passed over, from the damaged record's offset
    uint64_t resumed_at = 0;  // the found record's offset, or the end of the file
    std::string message;    // "FILE: skipped 37 bytes (byte 567890 to 567927); reading on at record 1235"
  };
  // After kDamaged: scans forward for the next marker whose record checks out (size, checksum). Does
  // nothing (found false, skipped 0) in any other state.
  Resynchronisation Resync();

  uint64_t records_read() const;  // whole records returned by Next
  uint64_t position() const;      // the offset Next reads from

 private:
  struct State;
  explicit RecordingReader(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace animera::tools
