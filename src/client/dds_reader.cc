// SPDX-License-Identifier: MIT
#include "client/dds_reader.h"

#include "protocol/pose.h"
#include "protocols/dds/topic.h"

namespace animera::client {

struct DdsReader::State {
  dds::PoseTopic topic;
  dds_entity_t reader = 0;
  dds_entity_t waitset = 0;
};

DdsReader::DdsReader(std::unique_ptr<State> state) : state_(std::move(state)) {}
DdsReader::DdsReader(DdsReader&&) noexcept = default;
DdsReader::~DdsReader() = default;  // the topic's participant takes the reader and the waitset with it

Result<DdsReader> DdsReader::Open(const DdsReaderOptions& options) {
  Result<dds::PoseTopic> topic = dds::PoseTopic::Open(options.domain, options.topic);
  if (!topic) return topic.error();
  Result<dds_entity_t> reader = topic->CreateReader(dds::TopicQos{options.reliable, options.history});
  if (!reader) return reader.error();
  const dds_entity_t waitset = dds_create_waitset(topic->participant());
  if (waitset < 0) return dds::DdsError("waitset", waitset);
  if (dds_return_t rc = dds_set_status_mask(*reader, DDS_DATA_AVAILABLE_STATUS); rc < 0) return dds::DdsError("status mask", rc);
  if (dds_return_t rc = dds_waitset_attach(waitset, *reader, 0); rc < 0) return dds::DdsError("waitset", rc);
  return DdsReader(std::unique_ptr<State>(new State{std::move(*topic), *reader, waitset}));
}

uint32_t DdsReader::Writers() const {
  dds_subscription_matched_status_t status{};
  if (dds_get_subscription_matched_status(state_->reader, &status) < 0) return 0;
  return status.current_count;
}

size_t DdsReader::Take(std::vector<DdsPose>& out, uint64_t timeout_ns) {
  dds_waitset_wait(state_->waitset, nullptr, 0, static_cast<dds_duration_t>(timeout_ns));
  constexpr size_t kBatch = 32;
  size_t taken = 0;
  for (;;) {
    void* samples[kBatch] = {};
    dds_sample_info_t infos[kBatch];
    const dds_return_t n = dds_take(state_->reader, samples, infos, kBatch, kBatch);  // loaned samples
    if (n <= 0) break;
    for (dds_return_t i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto& s = *static_cast<const animera_dds_Pose*>(samples[i]);
      DdsPose& pose = out.emplace_back();
      pose.stream = s.stream;
      pose.character = s.character;
      pose.sequence = s.frame_sequence;
      pose.session = s.source_session;
      pose.pose_time_ns = s.pose_time_ns;
      pose.capture_time_ns = s.capture_time_ns;
      pose.server_receive_time_ns = s.server_receive_time_ns;
      pose.server_send_time_ns = s.server_send_time_ns;
      pose.generation = s.retarget_generation;
      pose.rotations.resize(s.rotations._length);
      for (uint32_t j = 0; j < s.rotations._length; ++j) {
        const animera_dds_Rotation& q = s.rotations._buffer[j];
        pose.rotations[j] = Quat{q.x, q.y, q.z, q.w};
      }
      pose.root_position = Vec3(s.root_position.x, s.root_position.y, s.root_position.z);
      pose.root_joint = s.root_joint;
      if (s.timecode.rate_numerator != 0) {
        pose.timecode = timing::Timecode{s.timecode.hours, s.timecode.minutes, s.timecode.seconds, s.timecode.frames,
                                         {s.timecode.rate_numerator, s.timecode.rate_denominator, s.timecode.drop_frame}};
      }
      ++taken;
    }
    dds_return_loan(state_->reader, samples, n);
    if (static_cast<size_t>(n) < kBatch) break;
  }
  return taken;
}

}  // namespace animera::client
