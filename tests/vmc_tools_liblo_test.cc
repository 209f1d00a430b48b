// SPDX-License-Identifier: MIT
//
// The tools with VMC end to end (vmc_tools_harness.h): a server's VMC output recorded by record --listen,
// dumped (the character's bones in order, one Apply per frame) and replayed to a liblo marionette
// (tests/vmc/liblo_marionette.py, an OSC implementation we did not write), which must decode exactly
// what dump listed from the recording, datagram by datagram.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "io/bvh.h"
#include "loopback.h"
#include "protocols/native/messages.h"
#include "protocols/osc/osc.h"
#include "python_peer.h"
#include "server/server.h"
#include "test_support.h"
#include "tools/dump.h"
#include "tools/player.h"
#include "tools/recorder.h"
#include "tools/recording.h"
#include "tools/replayer.h"
#include "tools_support.h"
#include "vmc_tools_harness.h"
#include "protocols/registry/output_formats.h"

#ifndef ANIMERA_TEST_SOURCE_DIR
#error "define ANIMERA_TEST_SOURCE_DIR as the tests directory (it holds vmc/liblo_marionette.py)"
#endif

namespace animera::tools {
namespace {

using namespace vmc_tools_harness;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

const std::string kMarionette = ANIMERA_TEST_SOURCE_DIR "/vmc/liblo_marionette.py";

::testing::AssertionResult Contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << text << "' does not contain '" << part << "'";
}

// ---- End to end

// A minimal JSON reader for the marionette's lines: values keep their text, so numbers are parsed as
// the test needs them (strtof for floats, bit for bit).
struct Json {
  enum class Type { kNull, kBool, kNumber, kString, kArray, kObject } type = Type::kNull;
  std::string text;  // a number's text, a string's value, "true" or "false"
  std::vector<Json> items;
  std::vector<std::pair<std::string, Json>> fields;

  const Json* Get(std::string_view key) const {
    for (const auto& [k, v] : fields) {
      if (k == key) return &v;
    }
    return nullptr;
  }
};

class JsonReader {
 public:
  explicit JsonReader(std::string_view text) : s_(text) {}
  std::optional<Json> Read() {
    Json v;
    if (!Value(v)) return std::nullopt;
    Space();
    if (at_ != s_.size()) return std::nullopt;
    return v;
  }

 private:
  void Space() {
    while (at_ < s_.size() && (s_[at_] == ' ' || s_[at_] == '\t')) ++at_;
  }
  bool Eat(char c) {
    Space();
    if (at_ < s_.size() && s_[at_] == c) {
      ++at_;
      return true;
    }
    return false;
  }
  bool String(std::string& out) {
    if (!Eat('"')) return false;
    while (at_ < s_.size() && s_[at_] != '"') {
      char c = s_[at_++];
      if (c == '\\') {
        if (at_ >= s_.size()) return false;
        c = s_[at_++];
        if (c == 'u') {
          if (at_ + 4 > s_.size()) return false;
          const unsigned cp = static_cast<unsigned>(std::strtoul(std::string(s_.substr(at_, 4)).c_str(), nullptr, 16));
          at_ += 4;
          if (cp < 0x80) {
            out += static_cast<char>(cp);
          } else if (cp < 0x800) {
            out += static_cast<char>(0xc0 | cp >> 6);
            out += static_cast<char>(0x80 | (cp & 0x3f));
          } else {
            out += static_cast<char>(0xe0 | cp >> 12);
            out += static_cast<char>(0x80 | (cp >> 6 & 0x3f));
            out += static_cast<char>(0x80 | (cp & 0x3f));
          }
          continue;
        }
        const char* from = "\"\\/bfnrt";
        const char* to = "\"\\/\b\f\n\r\t";
        const char* found = std::strchr(from, c);
        if (found == nullptr) return false;
        c = to[found - from];
      }
      out += c;
    }
    return at_++ < s_.size();
  }
  bool Value(Json& v) {
    Space();
    if (at_ >= s_.size()) return false;
    const char c = s_[at_];
    if (c == '"') {
      v.type = Json::Type::kString;
      return String(v.text);
    }
    if (c == '[') {
      ++at_;
      v.type = Json::Type::kArray;
      if (Eat(']')) return true;
      do {
        v.items.emplace_back();
        if (!Value(v.items.back())) return false;
      } while (Eat(','));
      return Eat(']');
    }
    if (c == '{') {
      ++at_;
      v.type = Json::Type::kObject;
      if (Eat('}')) return true;
      do {
        std::string key;
        Space();
        if (!String(key) || !Eat(':')) return false;
        v.fields.emplace_back(std::move(key), Json{});
        if (!Value(v.fields.back().second)) return false;
      } while (Eat(','));
      return Eat('}');
    }
    const size_t end = s_.find_first_of(",]} ", at_);
    v.text = std::string(s_.substr(at_, end - at_));
    at_ = end == std::string_view::npos ? s_.size() : end;
    if (v.text == "true" || v.text == "false") {
      v.type = Json::Type::kBool;
    } else if (v.text == "null") {
      v.type = Json::Type::kNull;
    } else {
      v.type = Json::Type::kNumber;
    }
    return !v.text.empty();
  }

  std::string_view s_;
  size_t at_ = 0;
};

// One OSC message as dump listed it, or as liblo decoded it: arguments as text, strings unquoted.
struct ListedMessage {
  std::string address, tags;
  std::vector<std::string> args;
};
struct ListedRecord {
  size_t bytes = 0;
  std::vector<ListedMessage> messages;
};

// "ADDRESS ,TAGS ARG ARG ...", strings quoted with backslash escapes (bone names have none).
std::optional<ListedMessage> ParseMessageLine(std::string_view line) {
  ListedMessage m;
  const size_t space = line.find(" ,");
  if (space == std::string_view::npos || !line.starts_with('/')) return std::nullopt;
  m.address = std::string(line.substr(0, space));
  line.remove_prefix(space + 2);
  const size_t tags_end = line.find(' ');
  m.tags = std::string(line.substr(0, tags_end));
  line.remove_prefix(tags_end == std::string_view::npos ? line.size() : tags_end + 1);
  while (!line.empty()) {
    std::string arg;
    if (line.front() == '"') {
      size_t i = 1;
      for (; i < line.size() && line[i] != '"'; ++i) {
        if (line[i] == '\\') ++i;
        arg += line[i];
      }
      line.remove_prefix(std::min(line.size(), i + 2));
    } else {
      const size_t end = line.find(' ');
      arg = std::string(line.substr(0, end));
      line.remove_prefix(end == std::string_view::npos ? line.size() : end + 1);
    }
    m.args.push_back(std::move(arg));
  }
  return m;
}

// The OSC records of dump's listing, in order: each record line, then its indented message lines.
std::vector<ListedRecord> ParseListing(const std::string& out) {
  std::vector<ListedRecord> records;
  const std::vector<std::string> lines = Lines(out);
  for (size_t i = 3; i < lines.size(); ++i) {
    const std::string& line = lines[i];
    if (line.starts_with("summary:")) break;
    const std::string_view text = std::string_view(line).substr(std::min<size_t>(33, line.size()));
    if (line.starts_with(std::string(33, ' '))) {
      EXPECT_FALSE(records.empty()) << line;
      if (records.empty()) continue;
      const std::string_view message = text.substr(text.find_first_not_of(' '));
      if (message.starts_with("OSC bundle")) continue;  // a nested bundle (the server sends none)
      const std::optional<ListedMessage> m = ParseMessageLine(message);
      EXPECT_TRUE(m.has_value()) << line;
      if (m) records.back().messages.push_back(*m);
      continue;
    }
    ListedRecord r;
    unsigned long long index = 0;
    double seconds = 0;
    EXPECT_EQ(std::sscanf(line.c_str(), "%llu %lf %zu", &index, &seconds, &r.bytes), 3) << line;
    EXPECT_EQ(index, records.size()) << line;
    if (text.starts_with('/')) {
      const std::optional<ListedMessage> m = ParseMessageLine(text);
      EXPECT_TRUE(m.has_value()) << line;
      if (m) r.messages.push_back(*m);
    } else {
      EXPECT_TRUE(text.starts_with("OSC bundle (time tag immediately): ")) << line;
    }
    records.push_back(std::move(r));
  }
  return records;
}

// A marionette line: {"size":N,"bundle":B,"messages":[[address,types,[args...]],...]}.
std::optional<ListedRecord> ParseMarionetteLine(const std::string& line) {
  const std::optional<Json> j = JsonReader(line).Read();
  if (!j || j->Get("size") == nullptr || j->Get("messages") == nullptr) return std::nullopt;
  ListedRecord r;
  r.bytes = std::strtoull(j->Get("size")->text.c_str(), nullptr, 10);
  for (const Json& m : j->Get("messages")->items) {
    if (m.items.size() != 3) return std::nullopt;
    ListedMessage message{m.items[0].text, m.items[1].text, {}};
    for (const Json& a : m.items[2].items) message.args.push_back(a.text);
    r.messages.push_back(std::move(message));
  }
  return r;
}

// Arguments as dump listed them and as liblo decoded them: the same floats bit for bit (both print
// enough digits), the same integers and strings.
::testing::AssertionResult SameMessage(const ListedMessage& dumped, const ListedMessage& decoded) {
  if (dumped.address != decoded.address || dumped.tags != decoded.tags || dumped.args.size() != decoded.args.size()) {
    return ::testing::AssertionFailure() << dumped.address << " ," << dumped.tags << " (" << dumped.args.size()
                                         << " arguments) against liblo's " << decoded.address << " ," << decoded.tags
                                         << " (" << decoded.args.size() << ")";
  }
  for (size_t i = 0; i < dumped.args.size(); ++i) {
    const char tag = dumped.tags[i];
    const std::string &a = dumped.args[i], &b = decoded.args[i];
    bool same = a == b;
    if (tag == 'f') {
      const float x = std::strtof(a.c_str(), nullptr), y = std::strtof(b.c_str(), nullptr);
      same = std::memcmp(&x, &y, sizeof x) == 0;
    }
    if (!same) {
      return ::testing::AssertionFailure() << dumped.address << " argument " << i << " ('" << tag << "'): dump " << a
                                           << ", liblo " << b;
    }
  }
  return ::testing::AssertionSuccess();
}

TEST(VmcTools, RecordDumpAndReplayAServersVmcOutputThroughLiblo) {
  ASSERT_TRUE(test::PythonPeerAvailable(kMarionette));
  const std::string path = TempPath("server.rec");

  // record --listen stands where a VMC marionette would: the server's --vmc-out points at it.
  RecordOptions record;
  record.path = path;
  record.listen = net::Endpoint::LoopbackV4(0);
  RunningRecorder recorder(record);
  server::ServerConfig config = server::DefaultServerConfig();
  config.publish_every_frame = true;
  engine::Destination vmc;
  vmc.address = recorder.endpoint();
  vmc.stream = engine::kEveryStream;
  vmc.character = "unity";
  vmc.format = FindOutputFormat("vmc").value();
  config.destinations.push_back(vmc);
  const std::shared_ptr<const Skeleton> unity = config.characters.at("unity");
  std::optional<test::RunningServer> server(std::in_place, config);

  Result<BvhFile> capture = LoadBvh(test::Capture("01_01.bvh"));
  ASSERT_TRUE(capture.ok()) << capture.message();
  constexpr uint64_t kFrames = 30;
  PlayOptions play;
  play.server = server->ingress();
  play.stream = "walk";
  play.fps = 120;
  play.max_frames = kFrames;
  Result<PlayReport> played = Play(capture->skeleton, capture->motion, play);
  ASSERT_TRUE(played.ok()) << played.message();
  std::this_thread::sleep_for(200ms);
  server.reset();
  const RecordReport& recorded = recorder.Finish();
  ASSERT_TRUE(recorded.failure.empty()) << recorded.failure;
  std::printf("%s\n", recorded.Format().c_str());
  EXPECT_EQ(recorded.records, recorded.datagrams);
  EXPECT_EQ(recorded.osc, recorded.records);
  EXPECT_EQ(recorded.frames, 0u);
  // A loaded machine may lose the first frames while the retarget builds; nearly all must be there.
  EXPECT_GE(recorded.vmc_frames, kFrames * 8 / 10);
  EXPECT_LE(recorded.vmc_frames, kFrames);
  EXPECT_TRUE(Contains(recorded.Format(), Printf("%llu OSC datagrams, %llu VMC frames (Blend/Apply)",
                                                 static_cast<unsigned long long>(recorded.osc),
                                                 static_cast<unsigned long long>(recorded.vmc_frames))));

  // The recording as dump lists it: per frame the root, the character's bones in joint order, OK, T and
  // one Apply, the last message of the frame's last datagram.
  std::vector<std::vector<uint8_t>> payloads;
  {
    Result<RecordingReader> reader = RecordingReader::Open(path);
    ASSERT_TRUE(reader.ok()) << reader.message();
    for (Record r; reader->Next(r) == ReadResult::kRecord;) payloads.emplace_back(r.payload.begin(), r.payload.end());
  }
  ASSERT_EQ(payloads.size(), recorded.records);
  const DumpOutput listing = RunDump(path, false);
  ASSERT_TRUE(listing.report.ok()) << listing.report.message();
  EXPECT_FALSE(listing.report->lost);
  EXPECT_EQ(listing.report->osc, recorded.records);
  EXPECT_EQ(listing.report->vmc_frames, recorded.vmc_frames);
  EXPECT_EQ(listing.report->not_messages, 0u);
  EXPECT_TRUE(Contains(listing.out, Printf(": %llu OSC (%llu VMC frames)\n", static_cast<unsigned long long>(recorded.records),
                                           static_cast<unsigned long long>(recorded.vmc_frames))));
  const std::vector<ListedRecord> listed = ParseListing(listing.out);
  ASSERT_EQ(listed.size(), payloads.size());
  std::vector<std::string> bones;
  std::vector<std::string> want_bones;
  for (size_t j = 0; j < unity->size(); ++j) want_bones.push_back((*unity)[j].name);
  size_t frames = 0;
  bool root = false, ok = false, time = false;
  for (size_t i = 0; i < listed.size(); ++i) {
    EXPECT_EQ(listed[i].bytes, payloads[i].size());
    for (size_t k = 0; k < listed[i].messages.size(); ++k) {
      const ListedMessage& m = listed[i].messages[k];
      if (m.address == "/VMC/Ext/Root/Pos") {
        EXPECT_TRUE(bones.empty() && !root) << "record " << i << ": the root comes first, once";
        root = true;
      } else if (m.address == "/VMC/Ext/Bone/Pos") {
        ASSERT_EQ(m.tags, "sfffffff");
        bones.push_back(m.args[0]);
      } else if (m.address == "/VMC/Ext/OK") {
        ok = true;
      } else if (m.address == "/VMC/Ext/T") {
        time = true;
      } else if (m.address == "/VMC/Ext/Blend/Apply") {
        EXPECT_EQ(k + 1, listed[i].messages.size()) << "record " << i << ": Apply ends its datagram";
        EXPECT_TRUE(root && ok && time) << "frame " << frames;
        EXPECT_EQ(bones, want_bones) << "frame " << frames;
        bones.clear();
        root = ok = time = false;
        ++frames;
      } else {
        ADD_FAILURE() << "record " << i << ": unexpected " << m.address;
      }
    }
  }
  EXPECT_EQ(frames, recorded.vmc_frames);
  EXPECT_TRUE(bones.empty()) << "the recording ends with a whole frame";

  const DumpOutput csv = RunDump(path, true);
  ASSERT_TRUE(csv.report.ok()) << csv.report.message();
  EXPECT_EQ(csv.report->vmc_rows, recorded.vmc_frames * unity->size());
  const std::vector<std::string> rows = Lines(csv.out);
  ASSERT_EQ(rows.size(), 1 + csv.report->vmc_rows);
  EXPECT_EQ(rows[0], "record,frame,arrival_ns,bone,px,py,pz,qx,qy,qz,qw");
  for (size_t r = 1; r < rows.size(); ++r) {
    unsigned long long record_index = 0, frame = 0;
    ASSERT_EQ(std::sscanf(rows[r].c_str(), "%llu,%llu,", &record_index, &frame), 2) << rows[r];
    ASSERT_EQ(frame, (r - 1) / unity->size()) << rows[r];
    ASSERT_TRUE(Contains(rows[r], "," + want_bones[(r - 1) % unity->size()] + ","));
  }

  // Replayed to liblo's marionette: the same datagrams, of the same sizes, decoded as dump listed them.
  test::PythonPeer marionette(kMarionette, {"10", std::to_string(recorded.vmc_frames)});
  ASSERT_TRUE(marionette.started()) << "cannot run " << test::kSystemPython << ": " << marionette.error();
  const auto deadline = Clock::now() + 15s;
  const std::optional<std::string> hello = marionette.ReadLine(deadline);
  ASSERT_TRUE(hello.has_value()) << "the marionette printed nothing in time (its stderr is above)";
  unsigned port = 0;
  ASSERT_EQ(std::sscanf(hello->c_str(), "{\"port\":%u}", &port), 1) << "the marionette said: " << *hello;
  Result<ReplayReport> replayed = Replay(path, ReplayOptions{.destination = net::Endpoint::LoopbackV4(static_cast<uint16_t>(port))});
  ASSERT_TRUE(replayed.ok()) << replayed.message();
  EXPECT_EQ(replayed->sent, payloads.size());
  EXPECT_FALSE(replayed->lost);
  std::vector<ListedRecord> decoded;
  std::optional<std::string> done;
  while (std::optional<std::string> line = marionette.ReadLine(deadline)) {
    if (line->starts_with("{\"done\"")) {
      done = line;
      break;
    }
    const std::optional<ListedRecord> r = ParseMarionetteLine(*line);
    ASSERT_TRUE(r.has_value()) << "the marionette said: " << *line;
    decoded.push_back(*r);
  }
  ASSERT_TRUE(done.has_value()) << "the marionette did not finish in time; it decoded " << decoded.size() << " datagrams";
  EXPECT_EQ(*done, Printf("{\"done\":true,\"frames\":%llu,\"datagrams\":%zu}",
                          static_cast<unsigned long long>(recorded.vmc_frames), payloads.size()));
  ASSERT_EQ(decoded.size(), listed.size());
  for (size_t i = 0; i < decoded.size(); ++i) {
    ASSERT_EQ(decoded[i].bytes, payloads[i].size()) << "datagram " << i;
    ASSERT_EQ(decoded[i].messages.size(), listed[i].messages.size()) << "datagram " << i;
    for (size_t k = 0; k < decoded[i].messages.size(); ++k) {
      ASSERT_TRUE(SameMessage(listed[i].messages[k], decoded[i].messages[k])) << "datagram " << i << " message " << k;
    }
  }

  // And byte for byte, to a bare socket.
  test::DatagramCollector collector;
  Result<ReplayReport> again = Replay(path, ReplayOptions{.destination = collector.endpoint(), .speed = 4});
  ASSERT_TRUE(again.ok()) << again.message();
  const std::vector<test::CollectedDatagram> got = collector.Wait(payloads.size());
  ASSERT_EQ(got.size(), payloads.size());
  for (size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i].bytes, payloads[i]) << "datagram " << i;
  std::remove(path.c_str());
}

}  // namespace
}  // namespace animera::tools
