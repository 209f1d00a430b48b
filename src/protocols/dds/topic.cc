// SPDX-License-Identifier: MIT
#include "protocols/dds/topic.h"

#include <memory>

#include "protocol/pose.h"

namespace animera::dds {
namespace {

using Qos = std::unique_ptr<dds_qos_t, decltype(&dds_delete_qos)>;

Qos MakeQos(const TopicQos& q) {
  Qos qos(dds_create_qos(), &dds_delete_qos);
  // A reliable writer waits at most this long for room; it runs on the publisher's thread, never on the
  // frame loop, whose frames are refused and counted while it waits.
  dds_qset_reliability(qos.get(), q.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT, DDS_MSECS(100));
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, static_cast<int32_t>(q.history));
  return qos;
}

}  // namespace

Error DdsError(const std::string& what, dds_return_t code) { return MakeError("dds: " + what + ": " + dds_strretcode(code)); }

Result<PoseTopic> PoseTopic::Open(uint32_t domain, const std::string& name) {
  const dds_entity_t participant = dds_create_participant(domain, nullptr, nullptr);
  if (participant < 0) return DdsError("domain " + std::to_string(domain), participant);
  const dds_entity_t topic = dds_create_topic(participant, &animera_dds_Pose_desc, name.c_str(), nullptr, nullptr);
  if (topic < 0) {
    dds_delete(participant);
    return DdsError("topic '" + name + "'", topic);
  }
  return PoseTopic(participant, topic);
}

PoseTopic::~PoseTopic() {
  if (participant_ > 0) dds_delete(participant_);
}

Result<dds_entity_t> PoseTopic::CreateWriter(const TopicQos& qos) const {
  const dds_entity_t writer = dds_create_writer(participant_, topic_, MakeQos(qos).get(), nullptr);
  if (writer < 0) return DdsError("writer", writer);
  return writer;
}

Result<dds_entity_t> PoseTopic::CreateReader(const TopicQos& qos) const {
  const dds_entity_t reader = dds_create_reader(participant_, topic_, MakeQos(qos).get(), nullptr);
  if (reader < 0) return DdsError("reader", reader);
  return reader;
}

}  // namespace animera::dds
