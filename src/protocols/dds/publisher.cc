// SPDX-License-Identifier: MIT
#include "protocols/dds/publisher.h"

#include <atomic>
#include <thread>

#include "base/spsc_ring.h"
#include "protocol/pose.h"
#include "protocols/dds/pose_record.h"
#include "protocols/dds/topic.h"
#include "timing/timecode.h"

namespace animera::dds {
namespace {

static_assert(sizeof(animera_dds_Rotation) == sizeof(Quat), "a Pose's rotations are written straight from the record");

class Publisher final : public FrameSink {
 public:
  Publisher(PoseTopic topic, dds_entity_t writer, const SinkSetup& setup)
      : topic_(std::move(topic)), writer_(writer), name_(setup.topic), character_(setup.character), ring_(kRingRecords, kMaxRecordBytes) {
    stream_.reserve(kMaxStreamBytes);
    thread_ = std::thread([this] { Run(); });
  }
  ~Publisher() override {
    stop_.store(true);
    ring_.Wake();
    thread_.join();
  }

  bool Offer(std::span<const uint8_t> record) override {
    if (ring_.TryPush(record)) return true;
    refused_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }

  std::string Summary() const override {
    return "dds topic " + name_ + ": " + std::to_string(written_.load()) + " samples written, " + std::to_string(refused_.load()) +
           " frames refused (ring full), " + std::to_string(failed_.load()) + " writes failed";
  }

 private:
  void Run() {
    while (!stop_.load(std::memory_order_relaxed)) {
      const std::span<const uint8_t> record = ring_.Front();
      if (record.empty()) {
        ring_.Wait();
        continue;
      }
      Write(record);
      ring_.Pop();
    }
  }

  void Write(std::span<const uint8_t> record) {
    PoseRecordView view;
    if (!ReadRecord(record, view)) {
      failed_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    const PoseRecordHeader& h = view.header;
    stream_.assign(view.stream);  // within its reserve: no allocation
    animera_dds_Pose sample{};
    sample.stream = stream_.data();
    sample.character = character_.data();
    sample.frame_sequence = h.sequence;
    sample.source_session = h.session;
    sample.pose_time_ns = h.pose_time_ns;
    sample.capture_time_ns = h.capture_time_ns;
    sample.server_receive_time_ns = h.server_receive_time_ns;
    sample.server_send_time_ns = h.server_send_time_ns;
    sample.retarget_generation = h.generation;
    // Serialised by dds_write from the record itself; never freed through the sample.
    sample.rotations._buffer = const_cast<animera_dds_Rotation*>(reinterpret_cast<const animera_dds_Rotation*>(view.rotations.data()));
    sample.rotations._length = sample.rotations._maximum = h.joints;
    sample.rotations._release = false;
    sample.root_position = {h.root[0], h.root[1], h.root[2]};
    sample.root_joint = h.root_joint;
    if (const std::optional<timing::Timecode> t = timing::UnpackTimecode(h.timecode)) {
      sample.timecode = {t->hours, t->minutes, t->seconds, t->frames, static_cast<uint16_t>(t->rate.numerator),
                         static_cast<uint16_t>(t->rate.denominator), t->rate.drop_frame};
    }
    if (dds_write(writer_, &sample) < 0) {
      failed_.fetch_add(1, std::memory_order_relaxed);
    } else {
      written_.fetch_add(1, std::memory_order_relaxed);
    }
  }

  PoseTopic topic_;
  dds_entity_t writer_;
  std::string name_, character_, stream_;
  SpscRing ring_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> written_{0}, refused_{0}, failed_{0};
  std::thread thread_;
};

}  // namespace

Result<std::unique_ptr<FrameSink>> OpenPublisher(const SinkSetup& setup) {
  Result<PoseTopic> topic = PoseTopic::Open(setup.domain, setup.topic);
  if (!topic) return topic.error();
  Result<dds_entity_t> writer = topic->CreateWriter(TopicQos{setup.reliable, setup.history});
  if (!writer) return writer.error();
  return std::unique_ptr<FrameSink>(new Publisher(std::move(*topic), *writer, setup));
}

}  // namespace animera::dds
