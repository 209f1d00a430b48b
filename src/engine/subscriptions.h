// SPDX-License-Identifier: MIT
//
// Subscriptions: the server's record of each client (and of each configured destination), found by
// address and stream without allocating, and the conversation that makes, keeps and ends them
// (Subscribe, Heartbeat, Unsubscribe, expiry). Requests reach it proven (engine/admission.h).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>

#include "engine/admission.h"
#include "engine/engine_config.h"
#include "engine/outbox.h"
#include "engine/outputs.h"
#include "engine/streams.h"
#include "protocols/ingress.h"

namespace animera::engine {

struct Subscription {
  uint64_t id = 0;
  net::Endpoint address;
  uint8_t socket = 0;
  bool is_static = false;  // a configured destination: no acknowledgements, heartbeats or expiry
  size_t destination = 0;  // which one (an index into the configuration's destinations)
  std::string stream;
  uint64_t request_id = 0;
  const ControlEncoder* replies = nullptr;
  Output* output = nullptr;  // null: the stream is not on the server yet, and `wanted` waits for it
  OutputSpec wanted;
  uint64_t last_heard_ns = 0;
};

class Subscriptions {
 public:
  // `config` is the engine's, read as it is at each call.
  Subscriptions(const EngineConfig& config, StreamTable& streams, OutputTable& outputs, Admission& admission);
  ~Subscriptions();

  // A proven Subscribe, Heartbeat or Unsubscribe; answers go to `out`. Counts its drops in `drops`.
  void Serve(const ControlRequest& request, const Datagram& from, uint64_t now_ns, Outbox& out, DropCounts& drops);
  // A new stream: the subscriptions that came before it get their outputs (or are refused).
  void OnStream(Stream& stream, Outbox& out, DropCounts& drops);
  // Whether a client's subscription waits for a stream of this name (one not on the server yet).
  bool Awaits(std::string_view stream) const;
  // `output`'s build finished: its subscribers are answered; when it failed they are told and removed
  // (destinations wait for a skeleton that works).
  void OnBuilt(Output& output, Outbox& out, DropCounts& drops);
  // Subscriptions not heard from for subscription_expiry_ms end.
  void Expire(uint64_t now_ns);

  // A configured destination's subscription (`index` into the configuration's destinations) on
  // `stream`, unless it is there already.
  void AddStatic(size_t index, Stream& stream, OutputSpec spec, uint64_t now_ns);
  void Remove(Subscription& s);
  // Every recipient of the stream's outputs.
  void RemoveAllOf(Stream& stream);

  size_t size() const { return by_id_.size(); }
  // Every subscription (`visit` must not add or remove any). Allocation-free.
  template <class Visit>
  void ForEach(Visit&& visit) {
    for (auto& [id, s] : by_id_) visit(*s);
  }

 private:
  // (address, stream) -> subscription, looked up without building a key (heartbeats do not allocate).
  struct Key {
    net::Endpoint address;
    std::string stream;
  };
  struct KeyView {
    const net::Endpoint& address;
    std::string_view stream;
  };
  struct KeyHash {
    using is_transparent = void;
    size_t operator()(const KeyView& k) const { return k.address.Hash() * 31 + std::hash<std::string_view>()(k.stream); }
    size_t operator()(const Key& k) const { return (*this)(KeyView{k.address, k.stream}); }
  };
  struct KeyEqual {
    using is_transparent = void;
    template <class A, class B>
    bool operator()(const A& a, const B& b) const {
      return a.address == b.address && std::string_view(a.stream) == std::string_view(b.stream);
    }
  };

  Subscription* Find(const net::Endpoint& address, std::string_view stream);
  void Subscribe(const ControlRequest& request, const Datagram& from, uint64_t now_ns, Outbox& out, DropCounts& drops);
  // The spec a request asks for, or why it cannot be served.
  Result<OutputSpec> SpecOf(const ControlRequest& request, SubscriptionRequest& r, const std::string& where) const;
  // Both false when the answer does not fit a datagram: an Error ack saying so went instead.
  bool Acknowledge(const Subscription& s, Outbox& out);
  bool SendAck(const Subscription& s, AckStatus status, const std::string& message, Outbox& out);

  const EngineConfig& config_;
  StreamTable& streams_;
  OutputTable& outputs_;
  Admission& admission_;
  uint64_t next_id_ = 1;
  std::unordered_map<uint64_t, std::unique_ptr<Subscription>> by_id_;
  std::unordered_map<Key, uint64_t, KeyHash, KeyEqual> by_key_;
};

}  // namespace animera::engine
