// SPDX-License-Identifier: MIT
//
// The recording file (tools/recording.h): any bytes as a recording, read as `animera dump` and
// `replay` read one: RecordingReader::Open, then Next to the end, with Resync after each kDamaged
// record. The reader takes a path, so each input is written to an in-memory file (memfd_create) opened
// through /proc/self/fd: no file on disk, nothing to clean up. The reader must always finish: every
// Next either returns a record, moves past damage with Resync, or ends.
#include <sys/mman.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "tools/recording.h"

namespace {

[[noreturn]] void Fail(const char* what) {
  std::fprintf(stderr, "recording_fuzz: %s\n", what);
  std::abort();
}

struct MemoryFile {
  MemoryFile() : fd(::memfd_create("animera_fuzz_recording", MFD_CLOEXEC)) {
    if (fd < 0) Fail("memfd_create failed");
    path = "/proc/self/fd/" + std::to_string(fd);
  }
  ~MemoryFile() { ::close(fd); }
  void Write(const uint8_t* data, size_t size) {
    if (::ftruncate(fd, 0) != 0) Fail("ftruncate failed");
    size_t done = 0;
    while (done < size) {
      const ssize_t n = ::pwrite(fd, data + done, size - done, static_cast<off_t>(done));
      if (n <= 0) Fail("pwrite failed");
      done += static_cast<size_t>(n);
    }
  }
  int fd;
  std::string path;
};

volatile uint64_t g_sink;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace animera::tools;
  static MemoryFile file;
  file.Write(data, size);
  animera::Result<RecordingReader> reader = RecordingReader::Open(file.path);
  if (!reader) return 0;
  uint64_t sum = reader->info().description.size();
  Record record;
  // Each step reads at least one byte or ends, so a file of N bytes takes at most about N steps.
  for (size_t steps = 0;; ++steps) {
    if (steps > size + 16) Fail("the reader does not reach the end of the file");
    const ReadResult r = reader->Next(record);
    if (r == ReadResult::kRecord) {
      if (record.payload.size() > kMaxPayload) Fail("a payload larger than kMaxPayload");
      if (reinterpret_cast<uintptr_t>(record.payload.data()) % 16 != 0) Fail("a payload that is not 16-byte aligned");
      for (uint8_t b : record.payload) sum += b;
      sum += record.arrival_ns + record.index;
      continue;
    }
    if (r == ReadResult::kDamaged) {
      const uint64_t before = reader->position();
      const RecordingReader::Resynchronisation resync = reader->Resync();
      sum += resync.skipped + resync.message.size();
      if (resync.found && resync.resumed_at <= before) Fail("Resync did not move forward");
      continue;
    }
    sum += reader->problem().size();
    if (r == ReadResult::kTruncated || r == ReadResult::kError) {
      if (reader->Next(record) != ReadResult::kEnd) Fail("no kEnd after kTruncated or kError");
    }
    break;
  }
  g_sink = sum;
  return 0;
}
