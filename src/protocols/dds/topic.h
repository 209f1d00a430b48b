// SPDX-License-Identifier: MIT
//
// The pose topic (protocol/pose.idl) in a DDS domain: a participant of Cyclone DDS, the topic, and the
// writers and readers made on it with the output's QoS. Shared by the publisher and client::DdsReader, so
// both ends ask for the same QoS. Discovery is DDS's own (SPDP/SEDP); Cyclone reads its network settings
// from CYCLONEDDS_URI (docs/server.md, "DDS").
#pragma once

#include <cstdint>
#include <string>

#include <dds/dds.h>

#include "base/result.h"

namespace animera::dds {

struct TopicQos {
  bool reliable = false;  // else best effort
  uint32_t history = 1;   // keep last N samples per instance
};

class PoseTopic {
 public:
  static Result<PoseTopic> Open(uint32_t domain, const std::string& name);
  PoseTopic(PoseTopic&& other) noexcept : participant_(other.participant_), topic_(other.topic_) { other.participant_ = 0; }
  PoseTopic& operator=(PoseTopic&&) = delete;
  ~PoseTopic();  // deletes the participant, and with it every writer and reader made on it

  Result<dds_entity_t> CreateWriter(const TopicQos& qos) const;
  Result<dds_entity_t> CreateReader(const TopicQos& qos) const;
  dds_entity_t participant() const { return participant_; }

 private:
  PoseTopic(dds_entity_t participant, dds_entity_t topic) : participant_(participant), topic_(topic) {}
  dds_entity_t participant_ = 0;
  dds_entity_t topic_ = 0;
};

// "dds: <what>: <Cyclone's name for the code>".
Error DdsError(const std::string& what, dds_return_t code);

}  // namespace animera::dds
