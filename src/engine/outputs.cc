// SPDX-License-Identifier: MIT
#include "engine/outputs.h"

#include <algorithm>
#include <cmath>

#include "engine/streams.h"
#include "engine/subscriptions.h"

namespace animera::engine {

bool SameOutput(const OutputSpec& a, const OutputSpec& b) {
  return a.format == b.format && a.delivery == b.delivery && a.retarget == b.retarget && a.target && b.target &&
         (a.target == b.target || *a.target == *b.target);
}

size_t SlotsFor(const EngineConfig& config) { return config.publish_every_frame ? 16 : 1; }

void RetargetBuild::Run() {
  if (spec.retarget.contacts) {
    Result<JointMap> map = ChooseJointMap(*source, *spec.target, spec.retarget, where + " joint map");
    if (!map) {
      result = map.error();
      return;
    }
    Result<contacts::ContactRetarget> built = contacts::BuildContactRetarget(*source, *spec.target, *map, spec.retarget);
    if (!built) {
      result = MakeError(where + ": " + built.message());
      return;
    }
    result = std::move(built->retarget);
    contacts = std::move(built->contacts);
  } else {
    result = BuildRetarget(*source, *spec.target, spec.retarget, where + " joint map");
  }
  if (!result) return;
  Result<std::unique_ptr<EgressEncoder>> made =
      spec.format->make(EncoderSetup{stream, spec.target.get(), &result->table, generation, slots, time_origin_ns, timecode});
  if (!made) {
    result = MakeError(where + ": " + made.message());
    return;
  }
  encoder = std::move(*made);
}

OutputTable::OutputTable(const EngineConfig& config, BuildQueue queue, uint64_t time_origin_ns, PoseBoard* board)
    : config_(config), queue_(std::move(queue)), time_origin_ns_(time_origin_ns), board_(board) {}

OutputTable::~OutputTable() = default;

Output& OutputTable::For(Stream& stream, OutputSpec spec, const net::Endpoint& requester) {
  for (Output* o : stream.outputs) {
    if (SameOutput(o->spec, spec)) return *o;
  }
  auto output = std::make_unique<Output>();
  output->id = next_id_++;
  output->requested_by = requester.valid() ? requester.WithPort(0) : net::Endpoint();
  output->stream = &stream;
  output->spec = std::move(spec);
  output->recipients.reserve(4);
  Output& o = *output;
  stream.outputs.push_back(&o);
  outputs_.emplace(o.id, std::move(output));
  StartBuild(o);
  return o;
}

void OutputTable::Attach(Subscription& s, Output& output) {
  ++version_;
  s.output = &output;
  output.recipients.push_back({&s, s.address, s.socket});
}

void OutputTable::Detach(Subscription& s) {
  Output* o = s.output;
  if (o == nullptr) return;
  ++version_;
  s.output = nullptr;
  auto& list = o->recipients;
  list.erase(std::remove_if(list.begin(), list.end(), [&](const Output::Recipient& r) { return r.subscription == &s; }), list.end());
  if (!list.empty()) return;
  // Nobody receives it any more. It leaves the table now (a build still running for it finds no output
  // when it completes) and is freed once the outbox has sent any datagram of its slots.
  auto& outputs = o->stream->outputs;
  outputs.erase(std::remove(outputs.begin(), outputs.end(), o), outputs.end());
  clocked_.erase(std::remove(clocked_.begin(), clocked_.end(), o), clocked_.end());
  auto it = outputs_.find(o->id);
  retired_.push_back(std::move(it->second));
  outputs_.erase(it);
}

void OutputTable::StartBuild(Output& o) {
  Stream& stream = *o.stream;
  if (stream.skeleton == nullptr) {
    o.state = Output::State::kWaitingForSkeleton;
    return;
  }
  o.state = Output::State::kBuilding;
  // Generations count builds across all outputs, so a subscription moved to another output never sees
  // its generation go back.
  o.generation = next_generation_++;
  auto build = std::make_unique<RetargetBuild>();
  build->output_id = o.id;
  build->generation = o.generation;
  build->source = stream.skeleton;
  build->spec = o.spec;
  build->stream = stream.name;
  build->where = "output " + std::string(o.spec.format->name) + " of stream '" + stream.name + "' to '" + o.spec.target->name() + "'";
  build->slots = SlotsFor(config_);
  build->time_origin_ns = time_origin_ns_;
  build->timecode = config_.timecode.has_value();
  queue_(std::move(build));
}

Output* OutputTable::Install(std::unique_ptr<RetargetBuild> build) {
  auto it = outputs_.find(build->output_id);
  if (it == outputs_.end()) return nullptr;  // nobody wants it any more
  Output& o = *it->second;
  if (build->generation != o.generation) return nullptr;  // superseded by a newer build
  if (!build->result) {
    o.state = Output::State::kFailed;
    o.failure = build->result.message();
    o.retarget.reset();
    o.encoder.reset();
    o.contacts.reset();
    o.slots.clear();
    return &o;
  }
  o.retarget = std::make_shared<const Retarget>(std::move(*build->result));
  o.encoder = std::move(build->encoder);
  o.contacts = std::move(build->contacts);
  o.contact_restarts = o.stream->restarts();
  o.slots.clear();
  for (size_t i = 0; i < o.encoder->slots(); ++i) {
    o.slots.push_back({o.encoder->Rotations(i).first(o.retarget->table.target_joint_count), o.encoder->Datagrams(i)});
  }
  o.next_slot = 0;
  o.in_flight = 0;
  o.next_description_ns = 0;  // a new generation is described at once
  const timing::Delivery& delivery = o.spec.delivery;
  if (delivery != timing::Delivery{}) {
    timing::TimelineOptions options;
    options.smooth = delivery.smooth;
    options.smoothing = delivery.smoothing;
    const size_t joints = o.retarget->table.target_joint_count;
    o.timeline = std::make_unique<timing::Timeline>(joints, options);
    o.retargeted.assign(joints, Quat{});
    o.cursor = {};
    if (delivery.mode == timing::DeliveryMode::kClock) {
      o.tick_ns = static_cast<uint64_t>(std::llround(1e9 / delivery.rate_hz));
      o.next_tick_ns = 0;
      if (std::find(clocked_.begin(), clocked_.end(), &o) == clocked_.end()) clocked_.push_back(&o);
    }
  }
  o.state = Output::State::kReady;
  if (board_ != nullptr) o.track = std::make_shared<PoseTrack>(o.retarget->table.target_joint_count);
  o.contact_track = board_ != nullptr && o.contacts ? std::make_shared<ContactTrack>(o.contacts->rig()) : nullptr;
  ++version_;
  return &o;
}

std::string OutputTable::OverBudget(const Stream& stream, const OutputSpec& spec, const net::Endpoint& requester) const {
  for (const Output* o : stream.outputs) {
    if (SameOutput(o->spec, spec)) return {};  // shared: costs nothing more
  }
  size_t joints = spec.target->size();
  for (const auto& [id, o] : outputs_) joints += o->spec.target->size();
  if (joints > config_.max_output_joints) {
    return "the server's outputs would have " + std::to_string(joints) + " target joints, over its limit of " +
           std::to_string(config_.max_output_joints) + " (max_output_joints)";
  }
  const double cost = ClockCost(spec);
  if (cost == 0) return {};
  const net::Endpoint host = requester.valid() ? requester.WithPort(0) : net::Endpoint();
  double total = cost, from_host = cost;
  for (const auto& [id, o] : outputs_) {
    const double c = ClockCost(o->spec);
    total += c;
    if (host.valid() && o->requested_by == host) from_host += c;
  }
  const auto over = [](double would_cost, uint32_t limit, const char* whose, const char* name) {
    return "the clock deliveries " + std::string(whose) + " would cost " + std::to_string(std::llround(would_cost)) +
           " joints per second, over the limit of " + std::to_string(limit) + " (" + name + ")";
  };
  if (total > config_.max_clock_joint_rate) return over(total, config_.max_clock_joint_rate, "of this server", "max_clock_joint_rate");
  if (host.valid() && from_host > config_.max_clock_joint_rate_per_host) {
    return over(from_host, config_.max_clock_joint_rate_per_host, "this host asked for", "max_clock_joint_rate_per_host");
  }
  return {};
}

double ClockCost(const OutputSpec& spec) {
  if (spec.delivery.mode != timing::DeliveryMode::kClock) return 0;
  return spec.delivery.rate_hz * static_cast<double>(std::max<size_t>(spec.target->size(), kMinClockJoints));
}

std::string OutputTable::BuildsBusy(const net::Endpoint& host) const {
  const net::Endpoint requester = host.WithPort(0);
  size_t building = 0;
  for (const auto& [id, o] : outputs_) building += o->state == Output::State::kBuilding && o->requested_by == requester;
  if (building < config_.max_builds_per_host) return {};
  return std::to_string(building) + " retargets are already building for this host (max_builds_per_host); subscribe again shortly";
}

}  // namespace animera::engine
