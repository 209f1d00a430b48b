// SPDX-License-Identifier: MIT
//
// The tools with VMC (OSC over UDP) on hand-built datagrams (vmc_tools_harness.h): dump lists OSC records
// message by message (bundles, nested bundles, every argument type, invalid OSC with its reason) and
// writes one CSV row per /VMC/Ext/Bone/Pos, while native records keep their own lines, and record's
// report counts OSC datagrams and VMC frames. (vmc_tools_liblo_test.cc runs them end to end.)
#include <cstdlib>
#include <string>
#include <vector>

#include "protocols/native/messages.h"
#include "protocols/osc/osc.h"
#include "test_support.h"
#include "tools/dump.h"
#include "tools/recorder.h"
#include "tools/recording.h"
#include "tools_support.h"
#include "vmc_tools_harness.h"

namespace animera::tools {
namespace {

using namespace vmc_tools_harness;

// A recorder running in a thread until Finish().
// ---- Building OSC datagrams and recordings

constexpr osc::TimeTag Seconds(uint32_t whole, uint32_t fraction = 0) { return osc::TimeTag{whole} << 32 | fraction; }

struct OscBuilder {
  std::vector<uint8_t> buffer = std::vector<uint8_t>(4096);
  osc::Writer w{buffer};

  void Pose(const char* address, std::string_view name, std::initializer_list<float> values,
            const char* tags = "sfffffff") {
    w.BeginMessage(address, tags);
    w.AddString(name);
    for (const float f : values) w.AddFloat(f);
    w.EndMessage();
  }
  void Int(const char* address, int32_t v) {
    w.BeginMessage(address, "i");
    w.AddInt(v);
    w.EndMessage();
  }
  void Float(const char* address, float v) {
    w.BeginMessage(address, "f");
    w.AddFloat(v);
    w.EndMessage();
  }
  void Empty(const char* address) {
    w.BeginMessage(address, "");
    w.EndMessage();
  }
  std::vector<uint8_t> Take() {
    EXPECT_FALSE(w.overflowed());
    std::vector<uint8_t> bytes(w.bytes().begin(), w.bytes().end());
    w.Clear();
    return bytes;
  }
};

std::vector<uint8_t> SourceFrameBytes() {
  flatbuffers::FlatBufferBuilder builder;
  const Quat rotations[2] = {Quat{0, 0, 0, 1}, Quat{0.5f, 0.5f, 0.5f, 0.5f}};
  native::BuildSourceFrame(builder, {.stream = "walk", .sequence = 7, .session = 0xab, .capture_time_ns = 1000,
                                     .send_time_ns = 2000},
                           rotations);
  const std::span<const uint8_t> bytes = native::Bytes(builder);
  return {bytes.begin(), bytes.end()};
}

constexpr uint64_t kStart = 5'000'000'000ull;  // the synthetic recordings' first arrival
constexpr uint64_t kStep = 1'000'000;          // and the interval after it

void WriteRecording(const std::string& path, const std::vector<std::vector<uint8_t>>& payloads) {
  Result<RecordingWriter> writer = RecordingWriter::Create(path, "synthetic");
  ASSERT_TRUE(writer.ok()) << writer.message();
  for (size_t i = 0; i < payloads.size(); ++i) ASSERT_TRUE(writer->Append(payloads[i], kStart + i * kStep).ok());
  ASSERT_TRUE(writer->Close().ok());
}

std::string RecordLine(size_t index, size_t bytes, const std::string& what) {
  return Printf("%9zu %13.6f %7zu  ", index, static_cast<double>(index * kStep) / 1e9, bytes) + what;
}

TEST(VmcDump, ListsOscMessagesBundlesAndTheirArguments) {
  OscBuilder b;
  std::vector<std::vector<uint8_t>> records;
  b.Pose("/VMC/Ext/Bone/Pos", "Hips", {0, 0.95f, 0, 0, 0, 0, 1});
  records.push_back(b.Take());

  constexpr uint32_t k20250501 = 2'208'988'800u + 1'746'093'600u;  // 2025-05-01 10:00:00 UTC in NTP seconds
  b.w.BeginBundle(osc::kImmediately);
  b.Pose("/VMC/Ext/Root/Pos", "root", {0, 0, 0, 0, 0, 0, 1});
  b.w.BeginBundle(Seconds(k20250501, 0x80000000));
  b.w.BeginMessage("/a", "s");
  b.w.AddString("say \"hi\"\\\n");
  b.w.EndMessage();
  const uint8_t blob[] = {1, 2, 3};
  b.w.BeginMessage("/b", "ihdTFNI[ic]Sbtrm");
  b.w.AddInt(-7);
  b.w.AddInt64((int64_t{1} << 40) + 5);
  b.w.AddDouble(0.1);
  b.w.AddInt(3);
  b.w.AddChar('A');
  b.w.AddSymbol("sym");
  b.w.AddBlob(blob);
  b.w.AddTimeTag(Seconds(3));
  b.w.AddRgba(0x11223344);
  b.w.AddMidi(0x01903c7f);
  b.w.EndMessage();
  b.w.EndBundle();
  b.Int("/VMC/Ext/OK", 1);
  b.Float("/VMC/Ext/T", 1.5f);
  b.Empty("/VMC/Ext/Blend/Apply");
  b.w.EndBundle();
  records.push_back(b.Take());

  std::vector<uint8_t> bad_padding = records[0];
  bad_padding[18] = 'x';  // after "/VMC/Ext/Bone/Pos" and its NUL
  records.push_back(bad_padding);
  records.push_back(SourceFrameBytes());
  const uint8_t cut_bundle[] = {'#', 'b', 'u', 'n', 'd', 'l', 'e', 0, 0, 0, 0, 0};
  records.emplace_back(std::begin(cut_bundle), std::end(cut_bundle));
  const std::string path = TempPath("listing.rec");
  WriteRecording(path, records);

  const DumpOutput d = RunDump(path, false);
  ASSERT_TRUE(d.report.ok()) << d.report.message();
  EXPECT_FALSE(d.report->lost);
  EXPECT_EQ(d.report->records, 5u);
  EXPECT_EQ(d.report->osc, 2u);
  EXPECT_EQ(d.report->vmc_frames, 1u);
  EXPECT_EQ(d.report->frames, 1u);
  EXPECT_EQ(d.report->not_messages, 2u);
  const std::vector<std::string> lines = Lines(d.out);
  ASSERT_GE(lines.size(), 3u);
  const std::string indent(33, ' ');
  size_t bytes = 0;
  for (const std::vector<uint8_t>& r : records) bytes += r.size();
  const std::vector<std::string> want = {
      RecordLine(0, records[0].size(), "/VMC/Ext/Bone/Pos ,sfffffff \"Hips\" 0 0.95 0 0 0 0 1"),
      RecordLine(1, records[1].size(), "OSC bundle (time tag immediately): 6 messages; VMC: root, OK 1, T 1.5, Apply"),
      indent + "  /VMC/Ext/Root/Pos ,sfffffff \"root\" 0 0 0 0 0 0 1",
      indent + "  OSC bundle (time tag 2025-05-01 10:00:00.500000 UTC): 2 messages",
      indent + "    /a ,s \"say \\\"hi\\\"\\\\\\n\"",
      indent + "    /b ,ihdTFNI[ic]Sbtrm -7 1099511627781 0.1 true false nil infinitum [ 3 'A' ] \"sym\" blob[3]:010203 "
               "0x0000000300000000 0x11223344 0x01903c7f",
      indent + "  /VMC/Ext/OK ,i 1",
      indent + "  /VMC/Ext/T ,f 1.5",
      indent + "  /VMC/Ext/Blend/Apply ,",
      RecordLine(2, records[2].size(), "not a message: a non-zero padding byte after a string or blob (OSC, at byte 18)"),
      // A native message is described as before.
      RecordLine(3, records[3].size(),
                 "SourceFrame 'walk' seq 7 session 0x00000000000000ab, 2 joints; capture 1000 ns, send +1.0 us, "
                 "arrival +5002999.0 us"),
      RecordLine(4, records[4].size(),
                 "not a message: a string, argument or bundle element that runs past the end of its packet (OSC, at "
                 "byte 0)"),
      Printf("summary: 5 records (%zu bytes of datagrams) over 0.004000 s: 1 SourceFrame, 2 OSC (1 VMC frames), 2 not a "
             "message",
             bytes),
  };
  EXPECT_EQ(std::vector<std::string>(lines.begin() + 3, lines.end()), want);
  std::remove(path.c_str());
}

TEST(VmcDump, CsvHasOneRowPerBonePosNumberedByFrame) {
  OscBuilder b;
  std::vector<std::vector<uint8_t>> records;
  const float third = 1.0f / 3.0f, tiny = -1e-7f, odd = 0.1f;
  // Frame 0 across two bundles, with a Bone/Pos that lacks its floats; frame 1 likewise.
  for (int frame = 0; frame < 2; ++frame) {
    const float f = static_cast<float>(frame);
    b.w.BeginBundle();
    b.Pose("/VMC/Ext/Root/Pos", "root", {9, 9, 9, 0, 0, 0, 1});
    b.Pose("/VMC/Ext/Bone/Pos", "Hips", {f, 0.95f, third, 0, 0, tiny, 1});
    b.Pose("/VMC/Ext/Bone/Pos", "Left,Eye", {odd, f, 0, 0.5f, 0.5f, 0.5f, 0.5f});
    b.w.EndBundle();
    records.push_back(b.Take());
    b.w.BeginBundle();
    b.Pose("/VMC/Ext/Bone/Pos", "Neck", {1, 2, 3}, "sfff");
    b.Pose("/VMC/Ext/Bone/Pos", "Head", {0, 0.1f, 0, 0, 0, 0, 1});
    b.Int("/VMC/Ext/OK", 1);
    b.Empty("/VMC/Ext/Blend/Apply");
    b.w.EndBundle();
    records.push_back(b.Take());
  }
  records.push_back(SourceFrameBytes());  // the other protocol's frame: counted, no row
  const std::string path = TempPath("csv.rec");
  WriteRecording(path, records);

  const DumpOutput d = RunDump(path, true);
  ASSERT_TRUE(d.report.ok()) << d.report.message();
  EXPECT_EQ(d.report->vmc_rows, 6u);
  EXPECT_EQ(d.report->unreadable_bones, 2u);
  EXPECT_EQ(d.report->other_layout, 1u);
  EXPECT_EQ(d.report->vmc_frames, 2u);
  const auto row = [](size_t record, int frame, const char* bone, std::initializer_list<float> v) {
    std::string out = Printf("%zu,%d,%llu,%s", record, frame, static_cast<unsigned long long>(kStart + record * kStep), bone);
    for (const float f : v) out += Printf(",%.9g", f);
    return out;
  };
  const std::vector<std::string> want = {
      "record,frame,arrival_ns,bone,px,py,pz,qx,qy,qz,qw",
      row(0, 0, "Hips", {0, 0.95f, third, 0, 0, tiny, 1}),
      row(0, 0, "\"Left,Eye\"", {odd, 0, 0, 0.5f, 0.5f, 0.5f, 0.5f}),
      row(1, 0, "Head", {0, 0.1f, 0, 0, 0, 0, 1}),
      row(2, 1, "Hips", {1, 0.95f, third, 0, 0, tiny, 1}),
      row(2, 1, "\"Left,Eye\"", {odd, 1, 0, 0.5f, 0.5f, 0.5f, 0.5f}),
      row(3, 1, "Head", {0, 0.1f, 0, 0, 0, 0, 1}),
  };
  const std::vector<std::string> lines = Lines(d.out);
  EXPECT_EQ(lines, want);
  // 9 significant digits read back bit for bit.
  ASSERT_EQ(lines.size(), want.size());
  std::vector<std::string> fields;
  std::stringstream hips(lines[1]);
  for (std::string f; std::getline(hips, f, ',');) fields.push_back(f);
  ASSERT_EQ(fields.size(), 11u);
  EXPECT_EQ(std::strtof(fields[6].c_str(), nullptr), third);
  EXPECT_EQ(std::strtof(fields[9].c_str(), nullptr), tiny);

  // A recording whose first frame is native keeps the native layout; its Bone/Pos messages are counted.
  std::rotate(records.begin(), records.end() - 1, records.end());
  WriteRecording(path, records);
  const DumpOutput native = RunDump(path, true);
  ASSERT_TRUE(native.report.ok());
  EXPECT_EQ(native.report->other_layout, 6u);
  EXPECT_EQ(native.report->vmc_rows, 0u);
  const std::vector<std::string> native_lines = Lines(native.out);
  ASSERT_EQ(native_lines.size(), 3u);  // the header and the SourceFrame's two joints
  EXPECT_TRUE(native_lines[0].starts_with("frame,joint,qx,qy,qz,qw,px,py,pz,sequence,"));

  // No frame at all: the native header alone, as before.
  WriteRecording(path, {});
  EXPECT_EQ(RunDump(path, true).out,
            "frame,joint,qx,qy,qz,qw,px,py,pz,sequence,capture_time_ns,source_send_time_ns,server_receive_time_ns,"
            "server_send_time_ns,arrival_ns,stream,pose_time_ns,timecode\n");
  std::remove(path.c_str());
}

TEST(VmcRecord, TheReportCountsOscDatagramsAndVmcFrames) {
  RecordReport r;
  r.records = 40;
  r.bytes = 1000;
  r.duration_ns = 1'500'000'000;
  EXPECT_EQ(r.Format(), "recorded 40 records (1000 bytes) in 1.500 s: 0 frames, 0 acks");
  r.osc = 40;
  r.vmc_frames = 10;
  EXPECT_EQ(r.Format(), "recorded 40 records (1000 bytes) in 1.500 s: 40 OSC datagrams, 10 VMC frames (Blend/Apply)");
  r.frames = 3;
  EXPECT_EQ(r.Format(),
            "recorded 40 records (1000 bytes) in 1.500 s: 3 frames, 0 acks, 40 OSC datagrams, 10 VMC frames (Blend/Apply)");
}

}  // namespace
}  // namespace animera::tools
