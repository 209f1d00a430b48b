// SPDX-License-Identifier: MIT
#include "engine/destinations.h"

#include <netinet/in.h>

namespace animera::engine {

net::Endpoint SinkAddress(uint16_t n) {
  sockaddr_in6 address{};
  address.sin6_family = AF_INET6;
  address.sin6_addr.s6_addr[0] = 0x01;  // 100::/64
  address.sin6_port = htons(n);
  return net::Endpoint::FromSockaddr(reinterpret_cast<const sockaddr*>(&address), sizeof address);
}

OutputSpec DestinationSpec(const EngineConfig& config, size_t index) {
  const Destination& d = config.destinations[index];
  return OutputSpec{config.characters.at(d.character), d.retarget, d.format, d.delivery};
}

void AddDestination(const EngineConfig& config, size_t index, Stream& stream, Subscriptions& subscriptions, uint64_t now_ns) {
  subscriptions.AddStatic(index, stream, DestinationSpec(config, index), now_ns);
}

void DescribeToGroups(Output& o, uint64_t now_ns, Outbox& out) {
  if (o.state != Output::State::kReady || now_ns < o.next_description_ns) return;
  const std::span<const uint8_t> description = o.encoder->Description();
  if (description.empty()) return;
  bool described = false;
  for (const Output::Recipient& r : o.recipients) {
    if (!r.address.is_multicast()) continue;
    out.PushDatagram(description, r.address, r.socket, o.spec.format->keyed);  // the encoder keeps its bytes
    described = true;
  }
  if (described) o.next_description_ns = now_ns + kDescriptionPeriodNs;
}

std::vector<bool> CarryOver(const EngineConfig& running, EngineConfig& next, Subscriptions& subscriptions) {
  for (auto& [name, skeleton] : next.characters) {
    auto was = running.characters.find(name);
    if (was != running.characters.end() && *was->second == *skeleton) skeleton = was->second;
  }
  std::vector<int> kept_as(running.destinations.size(), -1);  // running destination -> its index in `next`
  std::vector<bool> carried(next.destinations.size(), false);
  for (size_t i = 0; i < running.destinations.size(); ++i) {
    const Destination& was = running.destinations[i];
    for (size_t j = 0; j < next.destinations.size(); ++j) {
      const Destination& is = next.destinations[j];
      if (!carried[j] && was == is && running.characters.at(was.character) == next.characters.at(is.character)) {
        kept_as[i] = static_cast<int>(j);
        carried[j] = true;
        break;
      }
    }
  }
  std::vector<Subscription*> removed;
  subscriptions.ForEach([&](Subscription& s) {
    if (!s.is_static) return;
    if (kept_as[s.destination] < 0) {
      removed.push_back(&s);
    } else {
      s.destination = static_cast<size_t>(kept_as[s.destination]);
    }
  });
  for (Subscription* s : removed) subscriptions.Remove(*s);
  return carried;
}

std::vector<Output*> OutputsToRebuild(const EngineConfig& previous, const EngineConfig& now, OutputTable& outputs) {
  // The encoders' layouts: slots per output, and whether frames have room for a timecode.
  const bool layout_changed = SlotsFor(now) != SlotsFor(previous) || now.timecode.has_value() != previous.timecode.has_value();
  std::vector<Output*> changed;
  outputs.ForEach([&](Output& o) {
    bool rebuild = layout_changed && o.state != Output::State::kWaitingForSkeleton;
    for (const auto& [name, skeleton] : previous.characters) {
      if (skeleton != o.spec.target) continue;
      auto current = now.characters.find(name);
      if (current != now.characters.end() && current->second != skeleton) {
        o.spec.target = current->second;
        rebuild = true;
      }
    }
    if (rebuild) changed.push_back(&o);
  });
  return changed;
}

}  // namespace animera::engine
