// SPDX-License-Identifier: MIT
#include "tools/recorded_clip.h"

#include <algorithm>
#include <optional>
#include <vector>

#include "protocols/native/messages.h"
#include "tools/recording.h"

namespace animera::tools {

Result<RecordedClip> LoadRecordedClip(const std::string& path) {
  Result<RecordingReader> reader = RecordingReader::Open(path);
  if (!reader) return reader.error();
  std::optional<RecordedClip> clip;
  std::vector<uint64_t> arrivals;
  Record record;
  for (ReadResult r = reader->Next(record); r != ReadResult::kEnd; r = reader->Next(record)) {
    if (r != ReadResult::kRecord) return MakeError(reader->problem());
    const native::Inspection inspection = native::Inspect(record.payload);
    if (inspection.drop != DropReason::kNone) return MakeError(path + ": holds datagrams that are not our protocol's");
    if (inspection.kind == native::MessageKind::kSkeletonAnnouncement) {
      const auto& a = *flatbuffers::GetRoot<fb::SkeletonAnnouncement>(record.payload.data());
      const std::string stream = a.stream()->str();
      if (clip) {
        if (stream != clip->stream) return MakeError(path + ": more than one stream (" + clip->stream + ", " + stream + ")");
        continue;
      }
      Result<Skeleton> skeleton = native::ReadSkeleton(*a.skeleton(), path);
      if (!skeleton) return skeleton.error();
      clip.emplace(RecordedClip{stream, std::move(*skeleton), {}});
      clip->motion.joint_count = clip->skeleton.size();
    } else if (inspection.kind == native::MessageKind::kSourceFrame) {
      const auto& f = *flatbuffers::GetRoot<fb::SourceFrame>(record.payload.data());
      if (!clip || f.stream()->str() != clip->stream) return MakeError(path + ": a frame of a stream not announced before it");
      const std::span<const Quat> q = native::Rotations(f);
      if (q.size() != clip->motion.joint_count) {
        return MakeError(path + ": record " + std::to_string(record.index) + " has " + std::to_string(q.size()) + " joints, the stream's skeleton " +
                         std::to_string(clip->motion.joint_count));
      }
      clip->motion.rotations.insert(clip->motion.rotations.end(), q.begin(), q.end());
      clip->motion.root_positions.push_back(native::ToVec3(f.root_position()));
      arrivals.push_back(record.arrival_ns);
    } else {
      return MakeError(path + ": holds more than a source's announcements and frames");
    }
  }
  if (!clip || arrivals.empty()) return MakeError(path + ": no source frames");
  std::vector<uint64_t> intervals;
  for (size_t i = 1; i < arrivals.size(); ++i) intervals.push_back(arrivals[i] - arrivals[i - 1]);
  if (!intervals.empty()) {
    std::nth_element(intervals.begin(), intervals.begin() + static_cast<ptrdiff_t>(intervals.size() / 2), intervals.end());
    const uint64_t median = intervals[intervals.size() / 2];
    if (median > 0) clip->motion.frame_time = static_cast<double>(median) * 1e-9;
  }
  return std::move(*clip);
}

}  // namespace animera::tools
