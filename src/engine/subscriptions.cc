// SPDX-License-Identifier: MIT
#include "engine/subscriptions.h"

#include <algorithm>
#include <vector>

#include "engine/answers.h"

namespace animera::engine {
namespace {

// A host at max_builds_per_host is told to subscribe again after this long: builds take milliseconds.
constexpr uint32_t kBusyRetryMs = 100;

void Count(DropCounts& drops, DropReason reason) { ++drops[static_cast<size_t>(reason)]; }

}  // namespace

Subscriptions::Subscriptions(const EngineConfig& config, StreamTable& streams, OutputTable& outputs, Admission& admission)
    : config_(config), streams_(streams), outputs_(outputs), admission_(admission) {}

Subscriptions::~Subscriptions() = default;

Subscription* Subscriptions::Find(const net::Endpoint& address, std::string_view stream) {
  auto found = by_key_.find(KeyView{address, stream});
  return found == by_key_.end() ? nullptr : by_id_.at(found->second).get();
}

void Subscriptions::Serve(const ControlRequest& request, const Datagram& from, uint64_t now_ns, Outbox& out, DropCounts& drops) {
  using Kind = ControlRequest::Kind;
  if (request.kind == Kind::kSubscribe) return Subscribe(request, from, now_ns, out, drops);
  Subscription* existing = Find(from.from, request.stream);
  if (existing == nullptr || existing->is_static) {
    Count(drops, DropReason::kUnknownSubscription);
    // A server that restarted no longer knows the client: say so, so the client subscribes again.
    if (request.kind == Kind::kHeartbeat && admission_.AllowRequest(from.from, now_ns)) {
      std::vector<uint8_t> bytes;
      const std::string message = "not subscribed to stream '" + std::string(request.stream) + "'; subscribe again";
      request.replies->EncodeAck(MakeAck(request.stream, request.request_id, AckStatus::kError, message, nullptr, config_), bytes);
      out.Reply(bytes, from.from, from.socket, request.replies->keyed());
    }
    return;
  }
  if (request.kind == Kind::kHeartbeat) {
    existing->last_heard_ns = now_ns;
  } else {
    Remove(*existing);
  }
}

Result<OutputSpec> Subscriptions::SpecOf(const ControlRequest& request, SubscriptionRequest& r, const std::string& where) const {
  OutputSpec spec;
  if (r.target) {
    spec.target = std::make_shared<const Skeleton>(std::move(*r.target));
  } else if (!r.character.empty()) {
    auto character = config_.characters.find(r.character);
    if (character == config_.characters.end()) {
      std::string names;
      for (const auto& [name, skeleton] : config_.characters) names += (names.empty() ? "" : ", ") + name;
      return MakeError(where + ": no character named '" + r.character + "' (this server has: " + names + ")");
    }
    spec.target = character->second;
  } else {
    return MakeError(where + ": names no target (give a character name or a skeleton)");
  }
  if (!r.retarget.joint_map.empty() && !r.retarget.preset.empty()) {
    return MakeError(where + ": give a joint map or a preset, not both");
  }
  if (request.frames == nullptr) return MakeError(where + ": this port sends no frames");
  spec.retarget = std::move(r.retarget);
  spec.format = request.frames;
  spec.delivery = r.delivery;
  return spec;
}

void Subscriptions::Subscribe(const ControlRequest& request, const Datagram& from, uint64_t now_ns, Outbox& out, DropCounts& drops) {
  if (!admission_.AllowRequest(from.from, now_ns)) {
    Count(drops, DropReason::kSubscriptionLimit);  // a flood: no answer, so it cannot be amplified
    return;
  }
  auto refuse = [&](DropReason reason, const std::string& why, uint32_t retry_after_ms = 0) {
    Count(drops, reason);
    AckInfo ack = MakeAck(request.stream, request.request_id, AckStatus::kError, why, nullptr, config_);
    ack.retry_after_ms = retry_after_ms;
    std::vector<uint8_t> bytes;
    request.replies->EncodeAck(ack, bytes);
    out.Reply(bytes, from.from, from.socket, request.replies->keyed());
  };
  const std::string where = "subscription from " + from.from.ToString();
  if (request.stream.empty() || request.stream.size() > kMaxStreamName) {
    return refuse(DropReason::kStreamName, where + ": a stream name is 1 to " + std::to_string(kMaxStreamName) + " bytes");
  }
  // The limits that need nothing of the request's body come first: reading an inline skeleton of a
  // thousand joints costs far more than refusing it.
  Subscription* s = Find(from.from, request.stream);
  if (s == nullptr) {
    size_t from_host = 0;
    for (const auto& [id, other] : by_id_) from_host += other->address.SameHost(from.from);
    if (const std::string limit = admission_.SubscriptionLimit(by_id_.size(), from_host); !limit.empty()) {
      return refuse(DropReason::kSubscriptionLimit, limit);
    }
    if (const std::string busy = outputs_.BuildsBusy(from.from); !busy.empty()) {
      return refuse(DropReason::kSubscriptionLimit, where + ": " + busy, kBusyRetryMs);
    }
  }
  Result<SubscriptionRequest> read = request.ReadSubscription(where);
  if (!read) return refuse(DropReason::kBadSubscription, read.message());
  Result<OutputSpec> spec = SpecOf(request, *read, where);
  if (!spec) return refuse(DropReason::kBadSubscription, spec.message());

  if (s == nullptr) {
    auto fresh = std::make_unique<Subscription>();
    fresh->id = next_id_++;
    fresh->address = from.from;
    fresh->stream = std::string(request.stream);
    by_key_.emplace(Key{from.from, fresh->stream}, fresh->id);
    s = fresh.get();
    by_id_.emplace(s->id, std::move(fresh));
  }
  s->socket = from.socket;
  s->request_id = read->request_id;
  s->replies = request.replies;
  s->last_heard_ns = now_ns;
  // A Subscribe creates no stream (anyone can send one): it waits for the stream's announcement.
  Stream* stream = streams_.Find(request.stream);
  if (stream == nullptr) {
    outputs_.Detach(*s);
    s->wanted = std::move(*spec);
    Acknowledge(*s, out);
    return;
  }
  // A repeated Subscribe (the client missed the answer) keeps its output and its build.
  if (s->output == nullptr || !SameOutput(s->output->spec, *spec)) {
    if (const std::string over = outputs_.OverBudget(*stream, *spec, from.from); !over.empty()) {
      Remove(*s);
      return refuse(DropReason::kSubscriptionLimit, where + ": " + over);
    }
    if (const std::string busy = outputs_.BuildsBusy(from.from); !busy.empty()) {
      Remove(*s);
      return refuse(DropReason::kSubscriptionLimit, where + ": " + busy, kBusyRetryMs);
    }
    outputs_.Detach(*s);
    outputs_.Attach(*s, outputs_.For(*stream, std::move(*spec), from.from));
  } else {
    for (Output::Recipient& recipient : s->output->recipients) {
      if (recipient.subscription == s) recipient.socket = s->socket;  // it may have come in on another socket
    }
  }
  if (s->output->state == Output::State::kFailed) {
    const std::string failure = s->output->failure;
    Count(drops, DropReason::kBadSubscription);
    SendAck(*s, AckStatus::kError, failure, out);
    Remove(*s);
    return;
  }
  if (!Acknowledge(*s, out)) {
    Count(drops, DropReason::kBadSubscription);
    Remove(*s);
  }
}

void Subscriptions::OnStream(Stream& stream, Outbox& out, DropCounts& drops) {
  std::vector<Subscription*> waiting;
  for (auto& [id, sub] : by_id_) {
    if (!sub->is_static && sub->output == nullptr && sub->stream == stream.name) waiting.push_back(sub.get());
  }
  for (Subscription* sub : waiting) {
    std::string over = outputs_.OverBudget(stream, sub->wanted, sub->address);
    if (over.empty()) over = outputs_.BuildsBusy(sub->address);
    if (!over.empty()) {
      Count(drops, DropReason::kSubscriptionLimit);
      SendAck(*sub, AckStatus::kError, "subscription to stream '" + stream.name + "': " + over, out);
      Remove(*sub);
      continue;
    }
    outputs_.Attach(*sub, outputs_.For(stream, std::move(sub->wanted), sub->address));
  }
}

bool Subscriptions::Awaits(std::string_view stream) const {
  return std::any_of(by_id_.begin(), by_id_.end(), [&](const auto& entry) {
    const Subscription& s = *entry.second;
    return !s.is_static && s.output == nullptr && s.stream == stream;
  });
}

void Subscriptions::OnBuilt(Output& output, Outbox& out, DropCounts& drops) {
  std::vector<Subscription*> recipients;
  for (const Output::Recipient& r : output.recipients) recipients.push_back(r.subscription);
  if (output.state == Output::State::kFailed) {
    const std::string failure = output.failure;  // the last subscriber removed takes the output with it
    for (Subscription* s : recipients) {
      if (s->is_static) continue;
      SendAck(*s, AckStatus::kError, failure, out);
      Count(drops, DropReason::kBadSubscription);
      Remove(*s);
    }
    return;
  }
  for (Subscription* s : recipients) {
    if (!Acknowledge(*s, out)) {
      Count(drops, DropReason::kBadSubscription);
      Remove(*s);
    }
  }
}

void Subscriptions::Expire(uint64_t now_ns) {
  const uint64_t expiry = uint64_t{config_.subscription_expiry_ms} * 1'000'000;
  std::vector<Subscription*> expired;
  for (auto& [id, s] : by_id_) {
    if (!s->is_static && now_ns - s->last_heard_ns > expiry) expired.push_back(s.get());
  }
  for (Subscription* s : expired) Remove(*s);
}

void Subscriptions::AddStatic(size_t index, Stream& stream, OutputSpec spec, uint64_t now_ns) {
  for (const Output* o : stream.outputs) {
    for (const Output::Recipient& r : o->recipients) {
      if (r.subscription->is_static && r.subscription->destination == index) return;  // already there
    }
  }
  auto s = std::make_unique<Subscription>();
  s->id = next_id_++;
  s->address = config_.destinations[index].address;
  s->socket = kDestinationSocket;
  s->is_static = true;
  s->destination = index;
  s->stream = stream.name;
  s->last_heard_ns = now_ns;
  Subscription& ref = *s;
  by_id_.emplace(s->id, std::move(s));
  outputs_.Attach(ref, outputs_.For(stream, std::move(spec)));
}

void Subscriptions::Remove(Subscription& s) {
  outputs_.Detach(s);
  if (auto it = by_key_.find(KeyView{s.address, s.stream}); it != by_key_.end() && it->second == s.id) by_key_.erase(it);
  by_id_.erase(s.id);
}

void Subscriptions::RemoveAllOf(Stream& stream) {
  std::vector<Subscription*> recipients;
  for (const Output* o : stream.outputs) {
    for (const Output::Recipient& r : o->recipients) recipients.push_back(r.subscription);
  }
  for (Subscription* s : recipients) Remove(*s);
}

bool Subscriptions::Acknowledge(const Subscription& s, Outbox& out) {
  if (s.output == nullptr) {
    return SendAck(s, AckStatus::kPending,
                   "stream '" + s.stream + "' is not on this server yet; the retarget is built when its source announces it", out);
  }
  const Output& o = *s.output;
  switch (o.state) {
    case Output::State::kReady: return SendAck(s, AckStatus::kOk, o.retarget->coverage.Summary(), out);
    case Output::State::kWaitingForSkeleton:
      return SendAck(s, AckStatus::kPending,
                     "stream '" + o.stream->name + "' has not announced its skeleton yet; the retarget is built when it does", out);
    case Output::State::kBuilding: return true;  // acknowledged when the build completes
    case Output::State::kFailed: return SendAck(s, AckStatus::kError, o.failure, out);
  }
  return true;
}

bool Subscriptions::SendAck(const Subscription& s, AckStatus status, const std::string& message, Outbox& out) {
  if (s.is_static || s.replies == nullptr) return true;  // a destination asked for nothing
  std::vector<uint8_t> bytes;
  const bool fits = EncodeAck(*s.replies, MakeAck(s.stream, s.request_id, status, message, s.output, config_), config_, bytes);
  out.Reply(bytes, s.address, s.socket, s.replies->keyed());
  return fits;
}

}  // namespace animera::engine
