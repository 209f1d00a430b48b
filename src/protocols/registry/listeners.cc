// SPDX-License-Identifier: MIT
#include "protocols/registry/listeners.h"

#include "protocols/mocopi/decoder.h"
#include "protocols/natnet/decoder.h"
#include "protocols/native/decoder.h"
#include "protocols/registry/output_formats.h"
#include "protocols/vmc/decoder.h"

namespace animera {
namespace {

using Made = Result<std::unique_ptr<IngressDecoder>>;

Made NativeSources(const ListenerSettings&) { return Made(std::make_unique<native::Decoder>(native::Port::kIngress)); }

Made NativeSubscribers(const ListenerSettings&) {
  return Made(std::make_unique<native::Decoder>(native::Port::kSubscribers, FindOutputFormat("native").value()));
}

Made VmcPerformers(const ListenerSettings& s) { return Made(std::make_unique<vmc::Decoder>(vmc::DecoderOptions{s.stream, s.skeleton})); }

Made MocopiApps(const ListenerSettings& s) { return Made(std::make_unique<mocopi::Decoder>(mocopi::DecoderOptions{s.stream})); }

Made MotiveServers(const ListenerSettings& s) {
  Result<natnet::DecoderOptions> options = natnet::ParseDecoderOptions(s.options);
  if (!options) return options.error();
  return Made(std::make_unique<natnet::Decoder>(std::move(*options)));
}

// One row per kind of socket. VMC is never keyed: performer apps cannot add a tag.
const ListenerKind kListenerKinds[] = {
    {"ingress", "ingress", "sources: SourceFrames and SkeletonAnnouncements (protocol/README.md)", 47800, true, true, "",
     &NativeSources},
    {"subscribers", "subscribers", "subscribers: Subscriptions and StatsRequests (protocol/README.md)", 47801, true, true, "",
     &NativeSubscribers},
    {"vmc", "vmc-in", "VMC performers (OSC; docs/vmc.md): each sender a stream, vmc:ADDRESS:PORT unless named", 39539, false,
     false, "stream skeleton", &VmcPerformers},
    {"mocopi", "mocopi-in", "Sony mocopi apps (docs/suits.md): each sender host a stream, mocopi:ADDRESS unless named", 12351,
     false, false, "stream", &MocopiApps},
    {"natnet", "natnet-in",
     "OptiTrack Motive (NatNet; docs/suits.md): each skeleton and rigid body a stream, natnet:NAME; a client of Motive with "
     "`server HOST`",
     1511, false, false, "server version coordinates", &MotiveServers},
};

}  // namespace

std::span<const ListenerKind> ListenerKinds() { return kListenerKinds; }

Result<const ListenerKind*> FindListenerKind(std::string_view name) {
  std::string names;
  for (const ListenerKind& k : kListenerKinds) {
    if (k.name == name) return &k;
    names += (names.empty() ? "" : ", ") + std::string(k.name);
  }
  return MakeError("unknown listener '" + std::string(name) + "' (" + names + ")");
}

Result<net::Endpoint> ParseListenAddress(const ListenerKind& kind, std::string_view text) {
  return net::Endpoint::Parse(text, kind.default_port);
}

}  // namespace animera
