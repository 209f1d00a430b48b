// SPDX-License-Identifier: MIT
#include "tools/dump.h"

#include <time.h>

#include <array>
#include <charconv>
#include <cinttypes>
#include <cstring>
#include <ctime>
#include <map>
#include <optional>

#include "base/text_reader.h"
#include "tools/listing_text.h"
#include "tools/recording.h"
#include "protocols/native/messages.h"

namespace animera::tools {
namespace {

using native::MessageKind;
using listing::Hex, listing::Join, listing::TimecodeText, listing::kListedString, listing::OscLine, listing::Printf, listing::VmcTally,
    listing::WalkOsc;

constexpr size_t kKinds = static_cast<size_t>(MessageKind::kUnknown) + 1;

const char* KindName(MessageKind kind) {
  switch (kind) {
    case MessageKind::kSourceFrame: return "SourceFrame";
    case MessageKind::kSkeletonAnnouncement: return "SkeletonAnnouncement";
    case MessageKind::kSubscription: return "Subscription";
    case MessageKind::kSubscriptionAck: return "SubscriptionAck";
    case MessageKind::kTargetFrame: return "TargetFrame";
    case MessageKind::kStatsRequest: return "StatsRequest";
    case MessageKind::kStats: return "Stats";
    case MessageKind::kChallenge: return "Challenge";
    case MessageKind::kOutputDescription: return "OutputDescription";
    case MessageKind::kUnknown: break;
  }
  return "not a message";
}

std::string_view View(const flatbuffers::String* s) { return s ? s->string_view() : std::string_view(); }

// A time relative to the frame's capture ("+12.3 us"), or "-" when the frame does not carry it.
std::string Since(uint64_t t, uint64_t capture) {
  if (t == 0) return "-";
  if (capture == 0) return Printf("%" PRIu64 " ns", t);
  return Printf("%+.1f us", static_cast<double>(static_cast<int64_t>(t - capture)) / 1e3);
}

std::string Utc(uint64_t realtime_ns) {
  const time_t seconds = static_cast<time_t>(realtime_ns / 1'000'000'000);
  tm t{};
  gmtime_r(&seconds, &t);
  char text[64];
  std::strftime(text, sizeof text, "%Y-%m-%d %H:%M:%S UTC", &t);
  return text;
}

constexpr size_t kMessageColumn = 33;  // where a listing line's message starts: "%9s %13s %7s  "

// ---- The listing and the CSV

class Dumper {
 public:
  Dumper(const DumpOptions& options, std::FILE* out) : options_(options), out_(out) {}

  // The CSV's header waits for its first frame, which chooses the layout (Summary writes the native
  // one when there was none).
  void Header(const std::string& path, const RecordingInfo& info) {
    if (options_.csv) return;
    std::fprintf(out_, "recording %s: format %u, created %s\ndescription: %s\n", path.c_str(), info.version,
                 Utc(info.created_realtime_ns).c_str(), info.description.c_str());
    std::fprintf(out_, "%9s %13s %7s  %s\n", "record", "time (s)", "bytes", "message");
  }

  void Add(const Record& record, DumpReport& report) {
    if (!first_arrival_) first_arrival_ = record.arrival_ns;
    last_arrival_ = record.arrival_ns;
    bytes_ += record.payload.size();
    const native::Inspection inspection = native::Inspect(record.payload);
    if (inspection.drop != DropReason::kNone && osc::LooksLikeOsc(record.payload)) {
      AddOsc(record, report);
      return;
    }
    const bool valid = inspection.drop == DropReason::kNone;
    const MessageKind kind = valid ? inspection.kind : MessageKind::kUnknown;
    ++counts_[static_cast<size_t>(kind)];
    if (!valid) ++report.not_messages;
    const uint8_t* data = record.payload.data();
    if (valid) Learn(kind, data);
    if (valid && (kind == MessageKind::kSourceFrame || kind == MessageKind::kTargetFrame)) ++report.frames;
    if (options_.csv) {
      if (valid && kind == MessageKind::kSourceFrame) SourceRows(*flatbuffers::GetRoot<fb::SourceFrame>(data), record, report);
      if (valid && kind == MessageKind::kTargetFrame) TargetRows(*flatbuffers::GetRoot<fb::TargetFrame>(data), record, report);
      return;
    }
    Line(record, valid ? Describe(kind, data, record.arrival_ns) : Garbage(record.payload, inspection));
  }

  void Problem(const std::string& message) {
    if (!options_.csv) std::fprintf(out_, "%9s %13s %7s  damaged: %s\n", "-", "-", "-", message.c_str());
  }

  void Summary(const DumpReport& report) {
    if (options_.csv) {
      UseLayout(Layout::kNative);
      return;
    }
    std::string kinds;
    const auto add = [&](uint64_t n, const std::string& what) {
      if (n > 0) kinds += Printf("%s%" PRIu64 " %s", kinds.empty() ? "" : ", ", n, what.c_str());
    };
    for (size_t k = 0; k < kKinds; ++k) {
      if (k == static_cast<size_t>(MessageKind::kUnknown)) continue;
      add(counts_[k], KindName(static_cast<MessageKind>(k)));
    }
    add(report.osc, report.vmc_frames > 0 ? Printf("OSC (%" PRIu64 " VMC frames)", report.vmc_frames) : "OSC");
    add(counts_[static_cast<size_t>(MessageKind::kUnknown)], KindName(MessageKind::kUnknown));
    const double span = first_arrival_ ? static_cast<double>(last_arrival_ - *first_arrival_) / 1e9 : 0.0;
    std::fprintf(out_, "summary: %" PRIu64 " records (%" PRIu64 " bytes of datagrams) over %.6f s%s%s%s\n", report.records,
                 bytes_, span, kinds.empty() ? "" : ": ", kinds.c_str(), report.lost ? "; part of the file was lost" : "");
  }

 private:
  enum class Layout { kNone, kNative, kVmc };

  // The CSV's layout is the first frame's; true when `layout` is it.
  bool UseLayout(Layout layout) {
    if (layout_ == Layout::kNone) {
      layout_ = layout;
      std::fputs(layout == Layout::kVmc ? "record,frame,arrival_ns,bone,px,py,pz,qx,qy,qz,qw\n"
                                        : "frame,joint,qx,qy,qz,qw,px,py,pz,sequence,capture_time_ns,source_send_time_ns,"
                                          "server_receive_time_ns,server_send_time_ns,arrival_ns,stream,pose_time_ns,timecode\n",
                 out_);
    }
    return layout_ == layout;
  }

  void Line(const Record& record, const std::string& what) {
    const double t = static_cast<double>(static_cast<int64_t>(record.arrival_ns - *first_arrival_)) / 1e9;
    std::fprintf(out_, "%9" PRIu64 " %13.6f %7zu  %s\n", record.index, t, record.payload.size(), what.c_str());
  }

  void AddOsc(const Record& record, DumpReport& report) {
    const osc::ReadStatus status = osc::Validate(record.payload);
    if (!status.ok()) {
      ++counts_[static_cast<size_t>(MessageKind::kUnknown)];
      ++report.not_messages;
      if (!options_.csv) {
        Line(record, "not a message: " + std::string(osc::ReadResultDescription(status.result)) +
                         Printf(" (OSC, at byte %zu)", status.offset));
      }
      return;
    }
    ++report.osc;
    VmcTally tally;
    const auto on_message = [&](const osc::Message& m, osc::Arguments a) {
      tally.Add(m, a);
      if (m.address == "/VMC/Ext/Blend/Apply") ++report.vmc_frames;  // after the frame's rows: they share its number
      if (options_.csv && m.address == "/VMC/Ext/Bone/Pos") BoneRow(record, a, report);
    };
    lines_.clear();
    WalkOsc(record.payload, 0, lines_, on_message);
    if (options_.csv) return;
    if (const std::string vmc = tally.Text(); !vmc.empty() && lines_.size() > 1) lines_[0].text += "; " + vmc;
    Line(record, lines_[0].text);
    for (size_t i = 1; i < lines_.size(); ++i) {
      std::fprintf(out_, "%*s%s\n", static_cast<int>(kMessageColumn + 2 * lines_[i].depth), "", lines_[i].text.c_str());
    }
  }

  void BoneRow(const Record& record, osc::Arguments a, DumpReport& report) {
    std::string_view name;
    float v[7];
    bool read = a.NextString(name);
    for (float& f : v) read = read && a.NextFloat(f);
    if (!read) {
      ++report.unreadable_bones;
      return;
    }
    if (!UseLayout(Layout::kVmc)) {
      ++report.other_layout;
      return;
    }
    std::fprintf(out_, "%" PRIu64 ",%" PRIu64 ",%" PRIu64 ",%s,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", record.index,
                 report.vmc_frames, record.arrival_ns, CsvField(name).c_str(), v[0], v[1], v[2], v[3], v[4], v[5], v[6]);
    ++report.vmc_rows;
  }

  // Joint names for the CSV, from the announcements, acks and output descriptions recorded so far.
  void Learn(MessageKind kind, const uint8_t* data) {
    if (kind == MessageKind::kSkeletonAnnouncement) {
      const auto& a = *flatbuffers::GetRoot<fb::SkeletonAnnouncement>(data);
      std::vector<std::string>& names = source_names_[std::string(View(a.stream()))];
      names.clear();
      for (const fb::Joint* j : *a.skeleton()->joints()) names.emplace_back(View(j->name()));
    } else if (kind == MessageKind::kSubscriptionAck) {
      const auto& a = *flatbuffers::GetRoot<fb::SubscriptionAck>(data);
      if (a.target_joints() == nullptr || a.target_joints()->size() == 0) return;
      std::vector<std::string>& names = target_names_[std::string(View(a.stream()))];
      names.clear();
      for (const flatbuffers::String* s : *a.target_joints()) names.emplace_back(View(s));
    } else if (kind == MessageKind::kOutputDescription) {
      // A multicast group's: the same names, in frame order.
      const auto& d = *flatbuffers::GetRoot<fb::OutputDescription>(data);
      if (d.target() == nullptr) return;
      std::vector<std::string>& names = target_names_[std::string(View(d.stream()))];
      names.clear();
      for (const fb::Joint* j : *d.target()->joints()) names.emplace_back(View(j->name()));
    }
  }

  struct Times {
    uint64_t sequence, capture, source_send, server_receive, server_send, arrival, pose;
    std::string timecode;  // HH:MM:SS:FF (";" before the frames when drop-frame); empty when the frame has none
  };

  void Rows(std::span<const Quat> rotations, const std::vector<std::string>* names, int root, Vec3 root_position,
            const Times& t, std::string_view stream, DumpReport& report) {
    if (!UseLayout(Layout::kNative)) {
      ++report.other_layout;
      return;
    }
    const bool named = names != nullptr && names->size() == rotations.size();
    if (!named) ++report.unnamed_frames;
    const std::string quoted = CsvField(stream);
    for (size_t j = 0; j < rotations.size(); ++j) {
      const Quat& q = rotations[j];
      const Vec3 p = static_cast<int>(j) == root ? root_position : Vec3(0.0f);
      const std::string joint = named ? CsvField((*names)[j]) : "#" + std::to_string(j);
      std::fprintf(out_, "%" PRIu64 ",%s,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%" PRIu64 ",%" PRIu64 ",%" PRIu64 ",%" PRIu64
                         ",%" PRIu64 ",%" PRIu64 ",%s,%" PRIu64 ",%s\n",
                   frames_written_, joint.c_str(), q.x, q.y, q.z, q.w, p.x, p.y, p.z, t.sequence, t.capture, t.source_send,
                   t.server_receive, t.server_send, t.arrival, quoted.c_str(), t.pose, t.timecode.c_str());
    }
    ++frames_written_;
  }

  void SourceRows(const fb::SourceFrame& f, const Record& record, DumpReport& report) {
    const auto found = source_names_.find(View(f.stream()));
    Rows(native::Rotations(f), found == source_names_.end() ? nullptr : &found->second, 0, native::ToVec3(f.root_position()),
         {f.sequence(), f.capture_time_ns(), f.send_time_ns(), 0, 0, record.arrival_ns, 0, CsvTimecode(native::FromWire(f.timecode()))},
         View(f.stream()), report);
  }

  void TargetRows(const fb::TargetFrame& f, const Record& record, DumpReport& report) {
    const auto found = target_names_.find(View(f.stream()));
    Rows(native::Rotations(f), found == target_names_.end() ? nullptr : &found->second, f.root_joint(),
         native::ToVec3(f.root_position()),
         {f.sequence(), f.capture_time_ns(), f.source_send_time_ns(), f.server_receive_time_ns(), f.server_send_time_ns(),
          record.arrival_ns, f.pose_time_ns(), CsvTimecode(native::FromWire(f.timecode()))},
         View(f.stream()), report);
  }

  static std::string CsvTimecode(const std::optional<timing::Timecode>& timecode) {
    return timecode ? timing::FormatTimecode(*timecode) : std::string();
  }

  // Names with a comma, quote or line break are quoted as RFC 4180 says.
  static std::string CsvField(std::string_view s) {
    if (s.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(s);
    std::string out = "\"";
    for (const char c : s) {
      if (c == '"') out += '"';
      out += c;
    }
    return out + "\"";
  }

  static std::string Garbage(std::span<const uint8_t> payload, const native::Inspection& inspection) {
    std::string what = "not a message: " + std::string(DropReasonDescription(inspection.drop));
    if (inspection.kind != MessageKind::kUnknown) what += Printf(" (identifier of a %s)", KindName(inspection.kind));
    if (inspection.drop == DropReason::kUnknownIdentifier) {
      what += " (identifier " + Quoted(std::string_view(reinterpret_cast<const char*>(payload.data()) + 4, 4), kListedString) + ")";
    }
    return what;
  }

  std::string Describe(MessageKind kind, const uint8_t* data, uint64_t arrival) const {
    switch (kind) {
      case MessageKind::kSourceFrame: {
        const auto& f = *flatbuffers::GetRoot<fb::SourceFrame>(data);
        return Printf("SourceFrame '%s' seq %" PRIu64 " session %s, %zu joints; capture %s, send %s, arrival %s",
                      std::string(View(f.stream())).c_str(), f.sequence(), Hex(f.session()).c_str(), native::Rotations(f).size(),
                      f.capture_time_ns() ? Printf("%" PRIu64 " ns", f.capture_time_ns()).c_str() : "-",
                      Since(f.send_time_ns(), f.capture_time_ns()).c_str(), Since(arrival, f.capture_time_ns()).c_str()) +
               TimecodeText(native::FromWire(f.timecode()));
      }
      case MessageKind::kSkeletonAnnouncement: {
        const auto& a = *flatbuffers::GetRoot<fb::SkeletonAnnouncement>(data);
        const auto* joints = a.skeleton()->joints();
        return Printf("SkeletonAnnouncement '%s' session %s: skeleton '%s', %u joints (root %s)",
                      std::string(View(a.stream())).c_str(), Hex(a.session()).c_str(),
                      std::string(View(a.skeleton()->name())).c_str(), joints->size(),
                      joints->size() ? std::string(View(joints->Get(0)->name())).c_str() : "-");
      }
      case MessageKind::kSubscription: {
        const auto& s = *flatbuffers::GetRoot<fb::Subscription>(data);
        std::string target;
        if (s.character() != nullptr && s.character()->size() > 0) target = ", character '" + std::string(View(s.character())) + "'";
        if (s.target() != nullptr) target += Printf(", inline skeleton of %u joints", s.target()->joints()->size());
        if (s.token() != nullptr && s.token()->size() > 0) target += ", with a token";
        return Printf("Subscription %s '%s' request %s%s", fb::EnumNameSubscriptionAction(s.action()),
                      std::string(View(s.stream())).c_str(), Hex(s.request_id()).c_str(), target.c_str());
      }
      case MessageKind::kSubscriptionAck: {
        const AckInfo a = native::ReadSubscriptionAck(*flatbuffers::GetRoot<fb::SubscriptionAck>(data));
        std::string out = Printf("SubscriptionAck '%s' request %s %s", a.stream.c_str(), Hex(a.request_id).c_str(),
                                 std::string(AckStatusName(a.status)).c_str());
        if (!a.message.empty()) out += ": " + a.message;
        if (a.target_joint_count > 0 || a.source_joint_count > 0) {
          out += Printf("; coverage: %u of %u target joints mapped, %u source joints; unmapped targets: ", a.mapped,
                        a.target_joint_count, a.source_joint_count) +
                 Join(a.unmapped_targets) + "; unused sources: " + Join(a.unused_sources);
        }
        if (!a.target_joints.empty()) out += Printf("; %zu target joints in frame order", a.target_joints.size());
        if (a.heartbeat_interval_ms > 0) out += Printf("; heartbeat %u ms, expiry %u ms", a.heartbeat_interval_ms, a.expiry_ms);
        return out;
      }
      case MessageKind::kTargetFrame: {
        const auto& f = *flatbuffers::GetRoot<fb::TargetFrame>(data);
        const uint64_t c = f.capture_time_ns();
        return Printf("TargetFrame '%s' seq %" PRIu64 " generation %u, %zu joints, root joint %d; capture %s, source send %s, "
                      "server receive %s, server send %s, arrival %s",
                      std::string(View(f.stream())).c_str(), f.sequence(), f.retarget_generation(), native::Rotations(f).size(),
                      f.root_joint(), c ? Printf("%" PRIu64 " ns", c).c_str() : "-", Since(f.source_send_time_ns(), c).c_str(),
                      Since(f.server_receive_time_ns(), c).c_str(), Since(f.server_send_time_ns(), c).c_str(),
                      Since(arrival, c).c_str()) +
               TimecodeText(native::FromWire(f.timecode()));
      }
      case MessageKind::kStatsRequest: {
        const auto& r = *flatbuffers::GetRoot<fb::StatsRequest>(data);
        return "StatsRequest request " + Hex(r.request_id()) + (r.token() && r.token()->size() ? ", with a token" : "");
      }
      case MessageKind::kChallenge: {
        const auto& c = *flatbuffers::GetRoot<fb::Challenge>(data);
        return Printf("Challenge request %s: a %u-byte token", Hex(c.request_id()).c_str(), c.token() ? c.token()->size() : 0u);
      }
      case MessageKind::kStats: {
        const auto& s = *flatbuffers::GetRoot<fb::Stats>(data);
        return Printf("Stats request %s: uptime %.3f s, %" PRIu64 " datagrams in, %" PRIu64 " frames in, %" PRIu64
                      " frames out, %u subscribers",
                      Hex(s.request_id()).c_str(), static_cast<double>(s.uptime_ns()) / 1e9, s.datagrams_in(), s.frames_in(),
                      s.frames_out(), s.subscribers());
      }
      case MessageKind::kOutputDescription: {
        const auto& d = *flatbuffers::GetRoot<fb::OutputDescription>(data);
        return Printf("OutputDescription '%s' generation %u: character '%s', %u joints, root joint %d",
                      std::string(View(d.stream())).c_str(), d.retarget_generation(), std::string(View(d.character())).c_str(),
                      d.target() != nullptr ? d.target()->joints()->size() : 0u, d.root_joint());
      }
      case MessageKind::kUnknown: break;
    }
    return "not a message";
  }

  DumpOptions options_;
  std::FILE* out_;
  std::optional<uint64_t> first_arrival_;
  uint64_t last_arrival_ = 0, bytes_ = 0, frames_written_ = 0;
  std::array<uint64_t, kKinds> counts_{};
  Layout layout_ = Layout::kNone;
  std::vector<OscLine> lines_;  // of the OSC record being listed
  std::map<std::string, std::vector<std::string>, std::less<>> source_names_, target_names_;
};

}  // namespace

Result<DumpReport> Dump(const std::string& path, const DumpOptions& options, std::FILE* out, std::FILE* problems) {
  Result<RecordingReader> reader = RecordingReader::Open(path);
  if (!reader) return reader.error();
  DumpReport report;
  Dumper dumper(options, out);
  dumper.Header(path, reader->info());
  const auto problem = [&](const std::string& message) {
    report.lost = true;
    report.problems.push_back(message);
    dumper.Problem(message);
    if (problems != nullptr) std::fprintf(problems, "animera: %s\n", message.c_str());
  };
  Record record;
  for (bool reading = true; reading;) {
    switch (reader->Next(record)) {
      case ReadResult::kRecord:
        ++report.records;
        dumper.Add(record, report);
        break;
      case ReadResult::kEnd:
        reading = false;
        break;
      case ReadResult::kTruncated:
      case ReadResult::kError:
        problem(reader->problem());
        reading = false;
        break;
      case ReadResult::kDamaged:
        problem(reader->problem());
        problem(reader->Resync().message);
        break;
    }
  }
  dumper.Summary(report);
  return report;
}

}  // namespace animera::tools
