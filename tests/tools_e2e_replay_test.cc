// SPDX-License-Identifier: MIT
//
// Replay over real loopback sockets (tools_e2e_harness.h): a recording sent back byte for byte with its
// timing, selected by time, scaled by speed and looped; and damaged recordings through the dump and
// replay entry points, with their messages.
#include <atomic>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <thread>
#include <vector>

#include "test_support.h"
#include "tools/dump.h"
#include "tools/recording.h"
#include "tools/replayer.h"
#include "tools_e2e_harness.h"

namespace animera::tools {
namespace {

using namespace tools_e2e_harness;
using namespace std::chrono_literals;

// A recording of `count` datagrams `interval_ns` apart (every tenth one a burst of two sharing a
// time, as datagrams of one receive batch do), with payloads of varied sizes. `times` gets each
// record's arrival time.
std::vector<std::vector<uint8_t>> WriteTimedRecording(const std::string& path, size_t count, uint64_t interval_ns,
                                                      std::vector<uint64_t>* times = nullptr) {
  Result<RecordingWriter> writer = RecordingWriter::Create(path, "synthetic");
  EXPECT_TRUE(writer.ok());
  std::vector<std::vector<uint8_t>> payloads;
  uint64_t t = 5'000'000'000ull;
  for (size_t i = 0; i < count; ++i) {
    std::vector<uint8_t> p(i % 7 == 0 ? 0 : 20 + (i * 37) % 1400);
    for (size_t k = 0; k < p.size(); ++k) p[k] = static_cast<uint8_t>(i * 13 + k);
    if (i % 10 != 1) t += interval_ns;
    EXPECT_TRUE(writer->Append(p, t).ok());
    if (times != nullptr) times->push_back(t);
    payloads.push_back(std::move(p));
  }
  EXPECT_TRUE(writer->Close().ok());
  return payloads;
}

TEST(ToolsEndToEnd, ReplaySendsTheRecordingByteForByteWithItsTiming) {
  const std::string path = TempPath("timed.rec");
  constexpr size_t kCount = 200;
  constexpr uint64_t kInterval = 2'000'000;
  const std::vector<std::vector<uint8_t>> payloads = WriteTimedRecording(path, kCount, kInterval);
  Collector collector;
  ReplayOptions options;
  options.destination = collector.endpoint();
  Result<ReplayReport> report = Replay(path, options);
  ASSERT_TRUE(report.ok()) << report.message();
  std::printf("replay at speed 1, 2 ms intervals: %s\n", report->Format().c_str());
  EXPECT_EQ(report->sent, kCount);
  EXPECT_EQ(report->selected, kCount);
  EXPECT_FALSE(report->lost);
  EXPECT_EQ(report->interval_error.histogram().count(), kCount - 1);
  const std::vector<Datagram> got = collector.Wait(kCount);
  ASSERT_EQ(got.size(), kCount);
  for (size_t i = 0; i < kCount; ++i) ASSERT_EQ(got[i].bytes, payloads[i]) << "datagram " << i;
  // Receive intervals of the spaced datagrams (not the bursts): median near 2 ms, total near the
  // recorded span.
  std::vector<uint64_t> intervals;
  for (size_t i = 1; i < kCount; ++i) {
    if (i % 10 != 1) intervals.push_back(got[i].receive_ns - got[i - 1].receive_ns);
  }
  std::nth_element(intervals.begin(), intervals.begin() + static_cast<ptrdiff_t>(intervals.size() / 2), intervals.end());
  EXPECT_NEAR(static_cast<double>(intervals[intervals.size() / 2]), kInterval, 0.2 * kInterval);
  const double span = static_cast<double>(intervals.size()) * kInterval;
  EXPECT_NEAR(static_cast<double>(got.back().receive_ns - got.front().receive_ns), span, 0.1 * span);
  std::remove(path.c_str());
}

TEST(ToolsEndToEnd, ReplaySelectsByTimeScalesBySpeedAndLoops) {
  const std::string path = TempPath("select.rec");
  constexpr uint64_t kInterval = 2'000'000;
  std::vector<uint64_t> times;
  const std::vector<std::vector<uint8_t>> payloads = WriteTimedRecording(path, 100, kInterval, &times);
  {
    // --from 0.05 --until 0.1: the records 50 to 100 ms after the first.
    Collector collector;
    ReplayOptions options;
    options.destination = collector.endpoint();
    options.from_seconds = 0.05;
    options.until_seconds = 0.1;
    options.speed = 4;
    Result<ReplayReport> report = Replay(path, options);
    ASSERT_TRUE(report.ok()) << report.message();
    std::vector<size_t> selected;
    for (size_t i = 0; i < times.size(); ++i) {
      if (times[i] - times[0] >= 50'000'000 && times[i] - times[0] <= 100'000'000) selected.push_back(i);
    }
    ASSERT_GT(selected.size(), 20u);
    EXPECT_EQ(report->selected, selected.size());
    const std::vector<Datagram> got = collector.Wait(selected.size());
    ASSERT_EQ(got.size(), selected.size());
    for (size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i].bytes, payloads[selected[i]]) << i;
    // 50 ms of recording at four times the speed.
    EXPECT_NEAR(static_cast<double>(report->duration_ns), 12.5e6, 5e6);
  }
  {
    Collector collector;
    ReplayOptions options;
    options.destination = collector.endpoint();
    options.until_seconds = 0.02;
    options.loop = true;
    std::atomic<bool> stop{false};
    std::thread stopper([&] {
      std::this_thread::sleep_for(150ms);
      stop = true;
    });
    Result<ReplayReport> report = Replay(path, options, &stop);
    stopper.join();
    ASSERT_TRUE(report.ok()) << report.message();
    EXPECT_TRUE(report->stopped);
    EXPECT_GE(report->passes, 3u);
    const std::vector<Datagram> got = collector.Wait(report->sent);
    ASSERT_EQ(got.size(), report->sent);
    for (size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i].bytes, payloads[i % report->selected]) << i;
  }
  std::remove(path.c_str());
}

TEST(ToolsEndToEnd, BadRecordingsThroughDumpAndReplay) {
  const std::string path = TempPath("bad.rec");
  const std::vector<std::vector<uint8_t>> payloads = WriteTimedRecording(path, 30, 100'000);
  std::vector<uint8_t> bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const auto write = [&](std::span<const uint8_t> b) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  };
  Result<RecordingReader> probe = RecordingReader::Open(path);
  ASSERT_TRUE(probe.ok());
  std::vector<uint64_t> offsets;
  for (Record r; probe->Next(r) == ReadResult::kRecord;) offsets.push_back(r.offset);
  ASSERT_EQ(offsets.size(), 30u);

  // Cut short in the last record: 29 whole records, the cut reported, exit status "lost".
  write(std::span(bytes).first(bytes.size() - 3));
  DumpOutput d = RunDump(path, false);
  ASSERT_TRUE(d.report.ok());
  EXPECT_TRUE(d.report->lost);
  EXPECT_EQ(d.report->records, 29u);
  EXPECT_TRUE(Contains(d.problems, "animera: " + path + ": the file is cut short at byte " + std::to_string(bytes.size() - 3)));
  EXPECT_TRUE(Contains(d.problems, "record 29 at byte " + std::to_string(offsets[29])));
  EXPECT_TRUE(Contains(d.out, "damaged: " + path + ": the file is cut short"));
  {
    Collector collector;
    Result<ReplayReport> r = Replay(path, ReplayOptions{.destination = collector.endpoint()});
    ASSERT_TRUE(r.ok()) << r.message();
    EXPECT_TRUE(r->lost);
    EXPECT_EQ(r->sent, 29u);
    ASSERT_EQ(r->problems.size(), 1u);
    EXPECT_TRUE(Contains(r->problems[0], "cut short"));
    const std::vector<Datagram> got = collector.Wait(29);
    ASSERT_EQ(got.size(), 29u);
    for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].bytes, payloads[i]);
  }

  // A damaged byte in record 12: named by index and offset, then everything after it recovered.
  std::vector<uint8_t> damaged = bytes;
  damaged[offsets[12] + 8] ^= 0x10;
  write(damaged);
  d = RunDump(path, false);
  ASSERT_TRUE(d.report.ok());
  EXPECT_TRUE(d.report->lost);
  EXPECT_EQ(d.report->records, 29u);
  EXPECT_TRUE(Contains(d.problems, path + ": record 12 at byte " + std::to_string(offsets[12]) + ": checksum mismatch"));
  EXPECT_TRUE(Contains(d.problems, "skipped " + std::to_string(offsets[13] - offsets[12]) + " bytes"));
  EXPECT_TRUE(Contains(d.out, "       13 "));  // the listing goes on after the damage
  {
    Collector collector;
    Result<ReplayReport> r = Replay(path, ReplayOptions{.destination = collector.endpoint()});
    ASSERT_TRUE(r.ok()) << r.message();
    EXPECT_TRUE(r->lost);
    EXPECT_EQ(r->sent, 29u);
    ASSERT_EQ(r->problems.size(), 2u);
    EXPECT_TRUE(Contains(r->problems[0], "record 12 at byte " + std::to_string(offsets[12]) + ": checksum mismatch"));
    EXPECT_TRUE(Contains(r->problems[1], "reading on at record 13"));
    const std::vector<Datagram> got = collector.Wait(29);
    ASSERT_EQ(got.size(), 29u);
    for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].bytes, payloads[i < 12 ? i : i + 1]);
  }

  // Not a recording at all.
  const std::string bvh = test::Capture("01_01.bvh");
  d = RunDump(bvh, true);
  ASSERT_FALSE(d.report.ok());
  EXPECT_TRUE(Contains(d.report.message(), bvh + ": not an AnimeraMera recording (starts with \"HIERARCHY"));
  Result<ReplayReport> r = Replay(bvh, ReplayOptions{.destination = net::Endpoint::LoopbackV4(9)});
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Contains(r.message(), "not an AnimeraMera recording"));
  std::remove(path.c_str());
}

}  // namespace
}  // namespace animera::tools
