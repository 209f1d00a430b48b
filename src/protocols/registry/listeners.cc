// SPDX-License-Identifier: MIT
#include "protocols/registry/listeners.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>

#include "base/text_reader.h"
#include "math/euler.h"
#include "protocols/axis/decoder.h"
#include "protocols/mocopi/decoder.h"
#include "protocols/natnet/decoder.h"
#include "protocols/native/decoder.h"
#include "protocols/registry/output_formats.h"
#include "protocols/rokoko/decoder.h"
#include "protocols/vmc/decoder.h"
#include "protocols/xsens/decoder.h"

namespace animera {
namespace {

using Made = Result<std::unique_ptr<IngressDecoder>>;

Made NativeSources(const ListenerSettings&) { return Made(std::make_unique<native::Decoder>(native::Port::kIngress)); }

Made NativeSubscribers(const ListenerSettings&) {
  return Made(std::make_unique<native::Decoder>(native::Port::kSubscribers, FindOutputFormat("native").value()));
}

Made VmcPerformers(const ListenerSettings& s) { return Made(std::make_unique<vmc::Decoder>(vmc::DecoderOptions{s.stream, s.skeleton})); }

Made MocopiApps(const ListenerSettings& s) { return Made(std::make_unique<mocopi::Decoder>(mocopi::DecoderOptions{s.stream})); }

// `character N` follows one character id only; `unit m|cm|auto` says what MVN's positions are in.
Made XsensStreamers(const ListenerSettings& s) {
  xsens::DecoderOptions options;
  if (const std::string* id = s.Option("character")) {
    char* end = nullptr;
    const unsigned long value = std::strtoul(id->c_str(), &end, 10);
    if (id->empty() || *end != '\0' || !std::isdigit(static_cast<unsigned char>(id->front())) || value > 255) {
      return MakeError("character must be a whole number from 0 to 255, not '" + *id + "'");
    }
    options.character = static_cast<uint8_t>(value);
  }
  if (const std::string* unit = s.Option("unit")) {
    if (*unit == "m") {
      options.units_per_meter = 1.0;
    } else if (*unit == "cm") {
      options.units_per_meter = 100.0;
    } else if (*unit != "auto") {
      return MakeError("unit must be m, cm or auto, not '" + *unit + "'");
    }
  }
  return Made(std::make_unique<xsens::Decoder>(options));
}

// `skeleton FILE`: the performer's BVH export, checked against the broadcast's bones; `rotation ORDER`:
// Axis Neuron's Rotation setting for its BVH output, when not YXZ.
Made AxisNeurons(const ListenerSettings& s) {
  axis::DecoderOptions options;
  if (s.skeleton) {
    if (Status fits = axis::CheckSkeleton(*s.skeleton, s.skeleton_file.empty() ? "the skeleton" : s.skeleton_file); !fits) {
      return fits.error();
    }
    options.skeleton = s.skeleton;
  }
  for (const auto& [name, value] : s.options) {
    if (name != "rotation") return MakeError("unknown setting " + Quoted(name));
    const std::optional<EulerOrder> order = ParseEulerOrder(value);
    if (!order) return MakeError("rotation " + Quoted(value) + ": not a rotation order (three axes, e.g. YXZ)");
    options.rotation = *order;
  }
  return Made(std::make_unique<axis::Decoder>(std::move(options)));
}

Made MotiveServers(const ListenerSettings& s) {
  Result<natnet::DecoderOptions> options = natnet::ParseDecoderOptions(s.options);
  if (!options) return options.error();
  return Made(std::make_unique<natnet::Decoder>(std::move(*options)));
}

// A setting's number, whole and within [lo, hi].
Result<double> Number(const std::string& name, const std::string& text, double lo, double hi) {
  double value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size() || !std::isfinite(value) || value < lo || value > hi) {
    return MakeError(name + " must be a number from " + std::to_string(static_cast<long>(lo)) + " to " +
                     std::to_string(static_cast<long>(hi)) + " (got '" + text + "')");
  }
  return value;
}

Made RokokoStudios(const ListenerSettings& s) {
  rokoko::DecoderOptions options;
  if (const std::string* text = s.Option("max_actors")) {
    Result<double> n = Number("max_actors", *text, 1, 256);
    if (!n) return n.error();
    if (*n != std::floor(*n)) return MakeError("max_actors must be a whole number (got '" + *text + "')");
    options.max_actors = static_cast<size_t>(*n);
  }
  if (const std::string* text = s.Option("actor_timeout")) {
    Result<double> seconds = Number("actor_timeout", *text, 0, 3600);
    if (!seconds) return seconds.error();
    if (!(*seconds > 0)) return MakeError("actor_timeout must be more than 0 seconds (got '" + *text + "')");
    options.actor_timeout_ns = static_cast<uint64_t>(std::llround(*seconds * 1e9));
  }
  return Made(std::make_unique<rokoko::Decoder>(options));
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
    {"xsens", "xsens-in", "Xsens MVN network streamers (docs/suits.md): each character a stream, xsens:NAME", 9763, false, false,
     "character unit", &XsensStreamers},
    {"axis", "axis-in", "Noitom Axis Neuron / Axis Studio BVH broadcasts (docs/suits.md): each avatar a stream, axis:NAME",
     axis::kDefaultPort, false, false, "skeleton rotation", &AxisNeurons},
    {"natnet", "natnet-in",
     "OptiTrack Motive (NatNet; docs/suits.md): each skeleton and rigid body a stream, natnet:NAME; a client of Motive with "
     "`server HOST`",
     1511, false, false, "server version coordinates", &MotiveServers},
    {"rokoko", "rokoko-in", "Rokoko Studio Live, JSON v3 (docs/suits.md): each actor a stream, rokoko:NAME", 14043, false, false,
     "max_actors actor_timeout", &RokokoStudios},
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
