// SPDX-License-Identifier: MIT
#include "protocols/natnet/conversation.h"

#include "protocols/natnet/messages.h"

namespace animera::natnet {

Conversation::Conversation(std::optional<net::Endpoint> server, Timing timing)
    : server_(server), timing_(timing), state_(server ? State::kConnecting : State::kPassive) {}

void Conversation::OnServerInfo(uint64_t now_ns, bool multicast) {
  if (state_ == State::kPassive) return;
  unicast_ = !multicast;
  last_heard_ns_ = now_ns;
  // Motive answers a connect with it: whatever came before, the definitions are asked for now.
  state_ = State::kDescribing;
  next_ns_ = 0;
}

void Conversation::OnDefinitions(uint64_t now_ns) {
  if (state_ != State::kDescribing && state_ != State::kStreaming) return;
  last_heard_ns_ = now_ns;
  if (state_ == State::kDescribing) next_keep_alive_ns_ = now_ns;
  state_ = State::kStreaming;
  refresh_ = false;
}

void Conversation::OnModelsChanged() {
  if (state_ == State::kStreaming) refresh_ = true;
}

size_t Conversation::Due(uint64_t now_ns, std::span<OutgoingDatagram> out) {
  size_t n = 0;
  const auto send = [&](std::span<const uint8_t> bytes) {
    if (n == out.size()) return;
    out[n++] = OutgoingDatagram{bytes, *server_};
    ++sent_;
  };
  switch (state_) {
    case State::kPassive:
      break;
    case State::kStreaming:
      if (now_ns - last_heard_ns_ < timing_.silence_ns) {
        if (refresh_ && now_ns >= next_refresh_ns_) {
          send(ModelDefinitionsRequest());
          refresh_ = false;
          next_refresh_ns_ = now_ns + timing_.refresh_ns;
        }
        if (unicast_ && now_ns >= next_keep_alive_ns_) {
          send(KeepAlive());
          next_keep_alive_ns_ = now_ns + timing_.keep_alive_ns;
        }
        break;
      }
      // Motive went quiet (restarted, or dropped us): start again.
      state_ = State::kConnecting;
      next_ns_ = 0;
      [[fallthrough]];
    case State::kConnecting:
      if (next_ns_ == 0 || now_ns >= next_ns_) {
        send(ConnectRequest());
        next_ns_ = now_ns + timing_.retry_ns;
      }
      break;
    case State::kDescribing:
      if (next_ns_ == 0 || now_ns >= next_ns_) {
        send(ModelDefinitionsRequest());
        next_ns_ = now_ns + timing_.retry_ns;
      }
      break;
  }
  return n;
}

}  // namespace animera::natnet
