// SPDX-License-Identifier: MIT
#include "client/sender.h"

#include <utility>

#include "net/udp_socket.h"
#include "protocols/native/messages.h"
#include "protocols/source_slots.h"

namespace animera::client {

Sender::Sender(net::Endpoint server, std::string stream, uint64_t session, std::unique_ptr<Transport> transport)
    : server_(server), stream_(std::move(stream)), session_(session), transport_(std::move(transport)) {}

Sender::Sender(Sender&&) noexcept = default;
Sender& Sender::operator=(Sender&&) noexcept = default;
Sender::~Sender() = default;

Result<Sender> Sender::Open(const net::Endpoint& server, std::string stream, const SenderOptions& options,
                            std::unique_ptr<Transport> transport) {
  if (stream.empty()) return MakeError("sender to " + server.ToString() + ": the stream name is empty");
  if (transport == nullptr) {
    UdpTransport::Options transport_options;
    transport_options.key = options.key;
    Result<std::unique_ptr<UdpTransport>> udp = UdpTransport::Open(server, transport_options);
    if (!udp) return MakeError("sender '" + stream + "': " + udp.message());
    transport = std::move(*udp);
  }
  const uint64_t session = options.session ? *options.session : NewSession();
  return Sender(server, std::move(stream), session, std::move(transport));
}

Status Sender::Announce(const Skeleton& skeleton) {
  native::BuildSkeletonAnnouncement(builder_, stream_, session_, skeleton);
  if (builder_.GetSize() > kMaxDatagram) {
    return MakeError("sender '" + stream_ + "': the announcement of skeleton '" + skeleton.name() + "' (" +
                     std::to_string(skeleton.size()) + " joints) takes " + std::to_string(builder_.GetSize()) +
                     " bytes, more than one datagram (" + std::to_string(kMaxDatagram) + ")");
  }
  announced_joints_ = skeleton.size();
  if (const SendStatus sent = transport_->Send(native::Bytes(builder_)); !sent) {
    return MakeError("sender '" + stream_ + "': announcement: " + sent.message());
  }
  return Ok{};
}

SendStatus Sender::SendFrame(std::span<const Quat> rotations, Vec3 root_position, uint64_t capture_time_ns,
                             const std::optional<timing::Timecode>& timecode) {
  if (rotations.size() > kMaxJoints) {
    return SendStatus::Frame(SendStatus::Kind::kTooManyJoints, rotations.size(), kMaxJoints);
  }
  if (announced_joints_ && rotations.size() != *announced_joints_) {
    return SendStatus::Frame(SendStatus::Kind::kJointCountMismatch, rotations.size(), *announced_joints_);
  }
  native::SourceFrameFields fields;
  fields.stream = stream_;
  fields.sequence = ++sequence_;
  fields.session = session_;
  fields.capture_time_ns = capture_time_ns;
  fields.root_position = root_position;
  // Stamped as late as possible: the server measures network time from it.
  fields.send_time_ns = net::MonotonicNowNs();
  native::BuildSourceFrame(builder_, fields, rotations, timecode);
  return transport_->Send(native::Bytes(builder_));
}

void Sender::SetTransport(std::unique_ptr<Transport> transport) { transport_ = std::move(transport); }

}  // namespace animera::client
