// SPDX-License-Identifier: MIT
#include "protocols/registry/listeners.h"

#include "protocols/native/decoder.h"
#include "protocols/registry/output_formats.h"
#include "protocols/vmc/decoder.h"

namespace animera {
namespace {

std::unique_ptr<IngressDecoder> NativeSources(const ListenerSettings&) { return std::make_unique<native::Decoder>(native::Port::kIngress); }

std::unique_ptr<IngressDecoder> NativeSubscribers(const ListenerSettings&) {
  return std::make_unique<native::Decoder>(native::Port::kSubscribers, FindOutputFormat("native").value());
}

std::unique_ptr<IngressDecoder> VmcPerformers(const ListenerSettings& s) {
  return std::make_unique<vmc::Decoder>(vmc::DecoderOptions{s.stream, s.skeleton});
}

// One row per kind of socket. VMC is never keyed: performer apps cannot add a tag.
const ListenerKind kListenerKinds[] = {
    {"ingress", "ingress", "sources: SourceFrames and SkeletonAnnouncements (protocol/README.md)", 47800, true, true, false,
     &NativeSources},
    {"subscribers", "subscribers", "subscribers: Subscriptions and StatsRequests (protocol/README.md)", 47801, true, true, false,
     &NativeSubscribers},
    {"vmc", "vmc-in", "VMC performers (OSC; docs/vmc.md): each sender a stream, vmc:ADDRESS:PORT unless named", 39539, false,
     false, true, &VmcPerformers},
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
