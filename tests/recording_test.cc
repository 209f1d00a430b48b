// SPDX-License-Identifier: MIT
//
// The recording file format: writer and reader round trips, and every way a file can go wrong (cut
// short at each byte, a damaged byte in the middle, not a recording at all, a full disk, a killed
// writer), each with the message a person reads.
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "net/udp_socket.h"
#include "test_support.h"
#include "base/text_reader.h"
#include "tools/recording.h"

namespace animera::tools {
namespace {

// gmock is not part of the test build; this is its HasSubstr as an assertion.
::testing::AssertionResult Contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << text << "' does not contain '" << part << "'";
}

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "recording_test_" + std::to_string(::getpid()) + "_" + name;
}

std::vector<uint8_t> ReadBytes(const std::string& path) {
  const std::string text = ReadFile(path).value();
  return {text.begin(), text.end()};
}

void WriteBytes(const std::string& path, std::span<const uint8_t> bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

struct Written {
  std::vector<uint8_t> payload;
  uint64_t arrival_ns;
  uint64_t offset;
};

// Writes `count` records of pseudo-random sizes (the first empty, the second the largest allowed)
// and returns them with the offset each should have.
std::vector<Written> WriteRecording(const std::string& path, size_t count, uint32_t seed, size_t max_size = 3000,
                                    const RecordingWriterOptions& options = {}) {
  std::mt19937 random(seed);
  Result<RecordingWriter> writer = RecordingWriter::Create(path, "test recording", options);
  EXPECT_TRUE(writer.ok()) << writer.message();
  std::vector<Written> records;
  uint64_t offset = writer->bytes();
  for (size_t i = 0; i < count; ++i) {
    const size_t size = i == 0 ? 0 : i == 1 ? kMaxPayload : random() % (max_size + 1);
    Written w{std::vector<uint8_t>(size), 1'000'000'000ull + i * 8'333'333ull + random() % 1000, offset};
    for (uint8_t& b : w.payload) b = static_cast<uint8_t>(random());
    EXPECT_TRUE(writer->Append(w.payload, w.arrival_ns).ok());
    offset += kRecordHeaderSize + size;
    records.push_back(std::move(w));
  }
  EXPECT_EQ(writer->bytes(), offset);
  EXPECT_TRUE(writer->Close().ok());
  return records;
}

// Reads every whole record; returns how the reading ended.
ReadResult ReadAll(RecordingReader& reader, std::vector<Record>& out, std::vector<std::vector<uint8_t>>& payloads) {
  Record r;
  for (;;) {
    const ReadResult result = reader.Next(r);
    if (result != ReadResult::kRecord) return result;
    // Records start at any byte offset; the payload handed out is aligned for FlatBuffers all the same.
    EXPECT_EQ(reinterpret_cast<uintptr_t>(r.payload.data()) % 16, 0u) << "record " << r.index;
    out.push_back(r);
    payloads.emplace_back(r.payload.begin(), r.payload.end());
  }
}

TEST(Recording, Crc32MatchesZlib) {
  const std::string check = "123456789";
  EXPECT_EQ(Crc32({reinterpret_cast<const uint8_t*>(check.data()), check.size()}), 0xCBF43926u);
  EXPECT_EQ(Crc32({}), 0u);
  // Continuing over a split gives the same as one pass.
  const auto* p = reinterpret_cast<const uint8_t*>(check.data());
  EXPECT_EQ(Crc32({p + 4, 5}, Crc32({p, 4})), 0xCBF43926u);
}

TEST(Recording, RoundTripKeepsEveryPayloadAndTime) {
  const std::string path = TempPath("roundtrip.rec");
  // A small buffer, so the records cross many flushes.
  RecordingWriterOptions options;
  options.buffer_bytes = 70'000;
  const std::vector<Written> written = WriteRecording(path, 600, 7, 5000, options);
  Result<RecordingReader> reader = RecordingReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.message();
  EXPECT_EQ(reader->info().version, kRecordingVersion);
  EXPECT_EQ(reader->info().description, "test recording");
  EXPECT_GT(reader->info().created_realtime_ns, 1'600'000'000ull * 1'000'000'000ull);
  EXPECT_GT(reader->info().created_monotonic_ns, 0u);
  std::vector<Record> records;
  std::vector<std::vector<uint8_t>> payloads;
  EXPECT_EQ(ReadAll(*reader, records, payloads), ReadResult::kEnd);
  ASSERT_EQ(records.size(), written.size());
  for (size_t i = 0; i < written.size(); ++i) {
    EXPECT_EQ(records[i].index, i);
    EXPECT_EQ(records[i].offset, written[i].offset);
    EXPECT_EQ(records[i].arrival_ns, written[i].arrival_ns);
    ASSERT_EQ(payloads[i], written[i].payload) << "record " << i;
  }
  EXPECT_TRUE(payloads[0].empty());
  EXPECT_EQ(payloads[1].size(), kMaxPayload);
  EXPECT_EQ(reader->records_read(), written.size());
  Record r;
  EXPECT_EQ(reader->Next(r), ReadResult::kEnd);  // and stays at the end
  std::remove(path.c_str());
}

TEST(Recording, EmptyRecordingReadsAsNoRecords) {
  const std::string path = TempPath("empty.rec");
  WriteRecording(path, 0, 1);
  Result<RecordingReader> reader = RecordingReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.message();
  Record r;
  EXPECT_EQ(reader->Next(r), ReadResult::kEnd);
  std::remove(path.c_str());
}

TEST(Recording, WriterRejectsARecordLongerThanADatagram) {
  const std::string path = TempPath("oversize.rec");
  Result<RecordingWriter> writer = RecordingWriter::Create(path, "");
  ASSERT_TRUE(writer.ok());
  const std::vector<uint8_t> big(kMaxPayload + 1, 0xAB);
  const Status s = writer->Append(big, 1);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s.message(), path));
  EXPECT_TRUE(Contains(s.message(), "65508 bytes"));
  EXPECT_TRUE(Contains(s.message(), "65507"));
  // The writer is still usable.
  EXPECT_FALSE(writer->failed());
  EXPECT_TRUE(writer->Append(std::vector<uint8_t>(10, 1), 2).ok());
  EXPECT_TRUE(writer->Close().ok());
  Result<RecordingReader> reader = RecordingReader::Open(path);
  ASSERT_TRUE(reader.ok());
  std::vector<Record> records;
  std::vector<std::vector<uint8_t>> payloads;
  EXPECT_EQ(ReadAll(*reader, records, payloads), ReadResult::kEnd);
  EXPECT_EQ(records.size(), 1u);
  std::remove(path.c_str());
}

TEST(Recording, WriterMemoryDoesNotGrowWithTheRecording) {
  const std::string path = TempPath("bounded.rec");
  Result<RecordingWriter> writer = RecordingWriter::Create(path, "bounded");
  ASSERT_TRUE(writer.ok());
  const size_t capacity = writer->buffer_capacity();
  const std::vector<uint8_t> payload(500, 0x5A);
  for (uint64_t i = 0; i < 100'000; ++i) {
    ASSERT_TRUE(writer->Append(payload, i).ok());
    ASSERT_LE(writer->buffered_bytes(), capacity);
  }
  EXPECT_EQ(writer->buffer_capacity(), capacity);
  EXPECT_GT(writer->records_written(), 90'000u);  // most went to the file along the way
  const uint64_t bytes = writer->bytes();
  EXPECT_TRUE(writer->Close().ok());
  EXPECT_EQ(writer->records_written(), 100'000u);
  EXPECT_EQ(ReadBytes(path).size(), bytes);
  std::remove(path.c_str());
}

TEST(Recording, FlushIfDueWritesOldRecords) {
  const std::string path = TempPath("flush.rec");
  RecordingWriterOptions options;
  options.flush_interval_ns = 5'000'000;
  Result<RecordingWriter> writer = RecordingWriter::Create(path, "", options);
  ASSERT_TRUE(writer.ok());
  ASSERT_TRUE(writer->Append(std::vector<uint8_t>(100, 3), 1).ok());
  EXPECT_EQ(writer->records_written(), 0u);
  ::usleep(10'000);
  ASSERT_TRUE(writer->FlushIfDue(net::MonotonicNowNs()).ok());
  EXPECT_EQ(writer->records_written(), 1u);
  EXPECT_EQ(writer->buffered_bytes(), 0u);
  std::remove(path.c_str());
}

TEST(Recording, CutAtEveryByteOfTheLastRecordKeepsTheWholeOnes) {
  const std::string path = TempPath("whole.rec");
  const std::string cut = TempPath("cut.rec");
  std::vector<Written> written = WriteRecording(path, 12, 3, 200);
  const std::vector<uint8_t> bytes = ReadBytes(path);
  const uint64_t last = written.back().offset;
  for (uint64_t size = last; size < bytes.size(); ++size) {
    WriteBytes(cut, std::span(bytes).first(size));
    Result<RecordingReader> reader = RecordingReader::Open(cut);
    ASSERT_TRUE(reader.ok()) << reader.message();
    std::vector<Record> records;
    std::vector<std::vector<uint8_t>> payloads;
    const ReadResult end = ReadAll(*reader, records, payloads);
    ASSERT_EQ(records.size(), written.size() - 1) << "cut at " << size;
    for (size_t i = 0; i < records.size(); ++i) ASSERT_EQ(payloads[i], written[i].payload);
    if (size == last) {
      EXPECT_EQ(end, ReadResult::kEnd);  // a cut between records is a shorter recording, not damage
      continue;
    }
    ASSERT_EQ(end, ReadResult::kTruncated) << "cut at " << size << ": " << reader->problem();
    const std::string& p = reader->problem();
    EXPECT_TRUE(Contains(p, cut + ": the file is cut short at byte " + std::to_string(size)));
    EXPECT_TRUE(Contains(p, "record 11 at byte " + std::to_string(last)));
    EXPECT_TRUE(Contains(p, "recovered 11 whole records"));
    Record r;
    EXPECT_EQ(reader->Next(r), ReadResult::kEnd);
  }
  std::remove(path.c_str());
  std::remove(cut.c_str());
}

TEST(Recording, CutInsideTheHeaderIsReported) {
  const std::string path = TempPath("header.rec");
  WriteRecording(path, 2, 3);
  const std::vector<uint8_t> bytes = ReadBytes(path);
  for (size_t size : {5, 8, 20, 40, 50}) {
    WriteBytes(path, std::span(bytes).first(size));
    Result<RecordingReader> reader = RecordingReader::Open(path);
    ASSERT_FALSE(reader.ok()) << size;
    EXPECT_TRUE(Contains(reader.message(), path + ": the recording header is cut short")) << size;
  }
  std::remove(path.c_str());
}

class DamagedRecording : public ::testing::Test {
 protected:
  void SetUp() override {
    written_ = WriteRecording(path_, 40, 11, 400);
    bytes_ = ReadBytes(path_);
  }
  void TearDown() override { std::remove(path_.c_str()); }

  // Damages the file, reads it with resynchronisation, and checks that every record but `bad` came back.
  void ExpectRecovery(size_t bad, const std::string& expected_problem, bool expect_resync = true) {
    WriteBytes(path_, bytes_);
    Result<RecordingReader> reader = RecordingReader::Open(path_);
    ASSERT_TRUE(reader.ok()) << reader.message();
    Record r;
    std::vector<uint64_t> indices;
    bool damaged = false;
    for (;;) {
      const ReadResult result = reader->Next(r);
      if (result == ReadResult::kEnd) break;
      if (result == ReadResult::kDamaged) {
        ASSERT_FALSE(damaged) << "a second damage: " << reader->problem();
        damaged = true;
        EXPECT_EQ(reader->problem(), path_ + ": record " + std::to_string(bad) + " at byte " +
                                         std::to_string(written_[bad].offset) + ": " + expected_problem);
        ASSERT_EQ(reader->Next(r), ReadResult::kDamaged);  // it stays damaged until resynchronised
        const RecordingReader::Resynchronisation sync = reader->Resync();
        EXPECT_EQ(sync.found, expect_resync);
        if (expect_resync) {
          EXPECT_EQ(sync.resumed_at, written_[bad + 1].offset);
          EXPECT_EQ(sync.skipped, written_[bad + 1].offset - written_[bad].offset);
          EXPECT_TRUE(Contains(sync.message, "skipped " + std::to_string(sync.skipped) + " bytes"));
          EXPECT_TRUE(Contains(sync.message, "reading on at record " + std::to_string(bad + 1)));
        }
        continue;
      }
      ASSERT_EQ(result, ReadResult::kRecord) << reader->problem();
      indices.push_back(r.index);
      ASSERT_EQ(std::vector<uint8_t>(r.payload.begin(), r.payload.end()), written_[r.index].payload);
      EXPECT_EQ(r.offset, written_[r.index].offset);
    }
    EXPECT_TRUE(damaged);
    std::vector<uint64_t> expected;
    for (uint64_t i = 0; i < written_.size(); ++i) {
      if (i != bad && (expect_resync || i < bad)) expected.push_back(i);
    }
    EXPECT_EQ(indices, expected);
  }

  std::string path_ = TempPath("damaged.rec");
  std::vector<Written> written_;
  std::vector<uint8_t> bytes_;
};

TEST_F(DamagedRecording, AFlippedPayloadByteIsAChecksumMismatch) {
  bytes_[written_[20].offset + kRecordHeaderSize + written_[20].payload.size() / 2] ^= 0x40;
  ExpectRecovery(20, "checksum mismatch");
}

TEST_F(DamagedRecording, AFlippedTimeByteIsAChecksumMismatch) {
  bytes_[written_[7].offset + 9] ^= 0x01;
  ExpectRecovery(7, "checksum mismatch");
}

TEST_F(DamagedRecording, ADamagedMarkerIsNamed) {
  bytes_[written_[15].offset + 1] = 'X';
  ExpectRecovery(15, "no record marker (found 89 58 45 43)");
}

TEST_F(DamagedRecording, AnImpossibleSizeIsNamed) {
  bytes_[written_[30].offset + 6] = 0x7F;  // a size of millions
  ExpectRecovery(30, "payload size " + std::to_string(written_[30].payload.size() | 0x7F0000) +
                         " is over the limit of 65507 bytes");
}

TEST_F(DamagedRecording, ASizeRunningPastTheEndIsDamageWhenRecordsFollow) {
  // Record 38 claims more bytes than the file has left, but record 39 is whole behind it.
  bytes_[written_[38].offset + 5] = 0xF0;
  const size_t size = (written_[38].payload.size() & 0xFF) | 0xF000;
  ASSERT_GT(written_[38].offset + kRecordHeaderSize + size, bytes_.size());
  ExpectRecovery(38, "its size of " + std::to_string(size) + " bytes runs past the end of the file");
}

TEST_F(DamagedRecording, GarbageInsertedBetweenRecordsIsSkipped) {
  const std::vector<uint8_t> garbage = {0x89, 'R', 'E', 0x00, 1, 2, 3, 0x89, 0x89, 'R', 'E', 'C', 0xFF, 0xFF, 0xFF};
  bytes_.insert(bytes_.begin() + static_cast<ptrdiff_t>(written_[10].offset), garbage.begin(), garbage.end());
  // The garbage sits where record 10 should start; record 10 itself follows it whole, and the
  // damaged stretch counts as one record, so 10 comes back numbered 11 and so on.
  WriteBytes(path_, bytes_);
  Result<RecordingReader> reader = RecordingReader::Open(path_);
  ASSERT_TRUE(reader.ok());
  Record r;
  size_t good = 0;
  for (; reader->Next(r) == ReadResult::kRecord; ++good) {}
  EXPECT_EQ(good, 10u);
  EXPECT_TRUE(Contains(reader->problem(), "record 10 at byte " + std::to_string(written_[10].offset)));
  const RecordingReader::Resynchronisation sync = reader->Resync();
  EXPECT_TRUE(sync.found);
  EXPECT_EQ(sync.skipped, garbage.size());
  size_t after = 0;
  for (; reader->Next(r) == ReadResult::kRecord; ++after) {
    ASSERT_EQ(std::vector<uint8_t>(r.payload.begin(), r.payload.end()), written_[10 + after].payload);
    EXPECT_EQ(r.index, 11 + after);
  }
  EXPECT_EQ(after, 30u);
}

TEST_F(DamagedRecording, DamageInTheLastRecordLeavesNothingToResynchroniseOn) {
  bytes_[bytes_.size() - 1] ^= 0xFF;
  ExpectRecovery(39, "checksum mismatch", false);
}

TEST(Recording, AFileThatIsNotARecordingIsNamedAsSuch) {
  // A BVH capture.
  const std::string bvh = test::Capture("01_01.bvh");
  Result<RecordingReader> reader = RecordingReader::Open(bvh);
  ASSERT_FALSE(reader.ok());
  EXPECT_EQ(reader.message(), bvh + ": not an AnimeraMera recording (starts with \"HIERARCHY\\nROOT H...\")");

  // Random bytes.
  const std::string path = TempPath("random.bin");
  std::vector<uint8_t> random_bytes = {0x00, 0xFF, 'a', 'b', 0x10};
  WriteBytes(path, random_bytes);
  reader = RecordingReader::Open(path);
  ASSERT_FALSE(reader.ok());
  EXPECT_EQ(reader.message(), path + ": not an AnimeraMera recording (starts with \"\\x00\\xffab\\x10\")");

  // Empty.
  WriteBytes(path, {});
  reader = RecordingReader::Open(path);
  ASSERT_FALSE(reader.ok());
  EXPECT_EQ(reader.message(), path + ": not an AnimeraMera recording (the file is empty)");

  // A version from the future.
  WriteRecording(path, 1, 1);
  std::vector<uint8_t> bytes = ReadBytes(path);
  bytes[8] = 9;
  WriteBytes(path, bytes);
  reader = RecordingReader::Open(path);
  ASSERT_FALSE(reader.ok());
  EXPECT_EQ(reader.message(), path + ": recording format version 9; this program reads version 1");

  // A damaged header.
  bytes[8] = 1;
  bytes[20] ^= 1;  // the creation time, covered by the header checksum
  WriteBytes(path, bytes);
  reader = RecordingReader::Open(path);
  ASSERT_FALSE(reader.ok());
  EXPECT_EQ(reader.message(), path + ": the recording header is damaged (checksum mismatch)");

  // Missing.
  std::remove(path.c_str());
  reader = RecordingReader::Open(path);
  ASSERT_FALSE(reader.ok());
  EXPECT_EQ(reader.message(), path + ": cannot open: No such file or directory");
}

TEST(Recording, AFullDiskIsReportedWithWhatTheFileKeeps) {
  Result<RecordingWriter> full = RecordingWriter::Create("/dev/full", "");
  ASSERT_FALSE(full.ok());
  EXPECT_EQ(full.message(), "/dev/full: cannot write the recording header: No space left on device");

  // A file size limit stands in for a disk filling up mid-recording: the kernel takes part of a
  // buffer and then refuses, as it does with ENOSPC.
  const std::string path = TempPath("limit.rec");
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
  ::signal(SIGXFSZ, SIG_IGN);
  rlimit limited = old;
  limited.rlim_cur = 50'000;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &limited), 0);
  RecordingWriterOptions options;
  options.buffer_bytes = 0;  // the smallest buffer: one record's worth
  Result<RecordingWriter> writer = RecordingWriter::Create(path, "limited", options);
  ASSERT_TRUE(writer.ok()) << writer.message();
  Status failure = Ok{};
  const std::vector<uint8_t> payload(980, 7);
  uint64_t appended = 0;
  for (int i = 0; i < 200 && failure.ok(); ++i) {
    failure = writer->Append(payload, static_cast<uint64_t>(i));
    if (failure.ok()) ++appended;
  }
  const Status closed = writer->Close();
  ::setrlimit(RLIMIT_FSIZE, &old);
  ::signal(SIGXFSZ, SIG_DFL);
  ASSERT_FALSE(failure.ok());
  EXPECT_FALSE(closed.ok());
  const uint64_t kept = writer->records_written();
  EXPECT_GT(kept, 0u);
  EXPECT_LT(kept, appended);
  EXPECT_EQ(failure.message(), path + ": cannot write: File too large; the file keeps the first " + std::to_string(kept) +
                                   " records (" + std::to_string(writer->bytes()) + " bytes), the " +
                                   std::to_string(appended - kept) + " after them are lost");
  EXPECT_EQ(closed.message(), failure.message());
  // The file was cut back to its last whole record.
  EXPECT_EQ(ReadBytes(path).size(), writer->bytes());
  Result<RecordingReader> reader = RecordingReader::Open(path);
  ASSERT_TRUE(reader.ok());
  std::vector<Record> records;
  std::vector<std::vector<uint8_t>> payloads;
  EXPECT_EQ(ReadAll(*reader, records, payloads), ReadResult::kEnd);
  EXPECT_EQ(records.size(), kept);
  std::remove(path.c_str());
}

TEST(Recording, AWriterKilledMidRecordingLeavesWholeRecords) {
  const std::string path = TempPath("killed.rec");
  RecordingWriterOptions options;
  options.flush_interval_ns = 10'000'000;
  Result<RecordingWriter> writer = RecordingWriter::Create(path, "killed", options);
  ASSERT_TRUE(writer.ok());
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // Records whose bytes all equal their index's low byte, until killed.
    std::vector<uint8_t> payload;
    for (uint64_t i = 0;; ++i) {
      payload.assign(100 + i % 900, static_cast<uint8_t>(i));
      if (!writer->Append(payload, i).ok()) ::_exit(3);
      if (i % 8 == 0) {
        (void)writer->FlushIfDue(net::MonotonicNowNs());
        ::usleep(200);  // a recorder's pace, not a disk benchmark
      }
    }
  }
  ::usleep(300'000);
  ::kill(child, SIGKILL);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status));
  Result<RecordingReader> reader = RecordingReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.message();
  Record r;
  uint64_t n = 0;
  ReadResult end;
  while ((end = reader->Next(r)) == ReadResult::kRecord) {
    ASSERT_EQ(r.arrival_ns, n);
    ASSERT_EQ(r.payload.size(), 100 + n % 900);
    ASSERT_EQ(r.payload.front(), static_cast<uint8_t>(n));
    ASSERT_EQ(r.payload.back(), static_cast<uint8_t>(n));
    ++n;
  }
  EXPECT_GT(n, 100u);
  // Whole buffers go out in one write(2), so the file almost always ends on a record boundary;
  // either way nothing is damaged.
  EXPECT_TRUE(end == ReadResult::kEnd || end == ReadResult::kTruncated) << reader->problem();
  std::remove(path.c_str());
}

}  // namespace
}  // namespace animera::tools
