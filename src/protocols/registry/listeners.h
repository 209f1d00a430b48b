// SPDX-License-Identifier: MIT
//
// The protocols the server listens for, one registry row per kind of socket: the name a `listen` line
// and the startup report use, the `serve` flag, the default port, whether a shared key applies, and
// the decoder each socket gets. The shell binds whatever rows the configuration lists and knows no
// protocol itself. To add an ingress protocol: a decoder in its own folder under protocols/ and one row
// in listeners.cc (docs/architecture.md).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "base/result.h"
#include "net/endpoint.h"
#include "protocols/ingress.h"
#include "rig/skeleton.h"

namespace animera {

// What a socket's decoder is made with, from its `listen` line.
struct ListenerSettings {
  std::string stream;                        // every sender's stream name; empty: the protocol's own naming
  std::shared_ptr<const Skeleton> skeleton;  // the senders' skeleton; null: the protocol's own
  // The protocol's own settings (`listen natnet HOST server ADDRESS`), as given, in the line's order.
  std::vector<std::pair<std::string, std::string>> options;
  std::string skeleton_file;  // where `skeleton` was read from, as the `listen` line names it: for messages

  // The value of the option `name`; null when the line does not set it.
  const std::string* Option(std::string_view name) const {
    for (const auto& [key, value] : options) {
      if (key == name) return &value;
    }
    return nullptr;
  }
};

struct ListenerKind {
  std::string_view name;         // `listen NAME HOST[:PORT]`
  std::string_view flag;         // `serve --FLAG ADDRS`
  std::string_view description;  // one line, for help
  uint16_t default_port = 0;     // for an address given without one
  // With no `listen` line of this kind (and no flag), listen on loopback (127.0.0.1 and ::1) at the
  // default port; else only where asked.
  bool on_by_default = false;
  bool keyed = false;  // with a shared key: datagrams in must carry its tag, and those sent back carry it
  // The settings a `listen` line may give after the address, separated by spaces: "stream skeleton"
  // (`stream NAME`, `skeleton FILE`), and the protocol's own, which reach the decoder as options.
  std::string_view settings;
  // Fails, naming the setting, for settings the protocol cannot use.
  Result<std::unique_ptr<IngressDecoder>> (*make)(const ListenerSettings& settings) = nullptr;
};

// Every row, in the order the startup report lists them.
std::span<const ListenerKind> ListenerKinds();
// The row named `name`; the error lists the names there are.
Result<const ListenerKind*> FindListenerKind(std::string_view name);

// `HOST[:PORT]` ("[v6]" or "[v6]:PORT" for IPv6), taking `kind`'s default port when none is given.
Result<net::Endpoint> ParseListenAddress(const ListenerKind& kind, std::string_view text);

}  // namespace animera
