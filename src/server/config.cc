// SPDX-License-Identifier: MIT
#include "server/config.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <map>

#include "base/text_reader.h"
#include "io/formats.h"
#include "net/udp_socket.h"
#include "protocols/registry/output_formats.h"

namespace animera::server {
namespace {

Result<uint32_t> ParseMilliseconds(const TextReader& reader, std::string_view token, uint32_t lowest) {
  long long value = 0;
  if (!ParseInt(token, value) || value < lowest || value > std::numeric_limits<uint32_t>::max()) {
    return reader.Fail("expected a whole number of at least " + std::to_string(lowest) + ", not " + Quoted(token));
  }
  return static_cast<uint32_t>(value);
}

// `listen KIND HOST[:PORT] [SETTING VALUE]...`, with the settings the kind's row takes.
template <class Resolve>
Result<Listener> ParseListen(const TextReader& reader, const std::vector<std::string_view>& t, const Resolve& resolve) {
  std::string kinds;
  for (const ListenerKind& k : ListenerKinds()) kinds += (kinds.empty() ? "" : "|") + std::string(k.name);
  if (t.size() < 3) return reader.Fail("expected `listen " + kinds + " HOST[:PORT]`");
  Result<const ListenerKind*> kind = FindListenerKind(t[1]);
  if (!kind) return reader.Fail("listen: " + kind.message());
  Listener listener{*kind, std::string(t[2]), {}};
  const std::string what = "listen " + std::string(t[1]);
  if (Result<net::Endpoint> e = ParseListenAddress(**kind, listener.address); !e) return reader.Fail(what + ": " + e.message());
  if (t.size() > 3 && (*kind)->settings.empty()) return reader.Fail(what + ": takes only an address");
  std::vector<std::string_view> takes;
  for (std::string_view rest = (*kind)->settings; !rest.empty();) {
    const size_t space = rest.find(' ');
    takes.push_back(rest.substr(0, space));
    rest = space == std::string_view::npos ? std::string_view() : rest.substr(space + 1);
  }
  for (size_t i = 3; i < t.size(); i += 2) {
    if (i + 1 >= t.size()) return reader.Fail(what + ": " + Quoted(t[i]) + " needs a value");
    if (std::find(takes.begin(), takes.end(), t[i]) == takes.end()) {
      return reader.Fail(what + ": unknown setting " + Quoted(t[i]) + " (" + std::string((*kind)->settings) + ")");
    }
    if (t[i] == "stream") {
      listener.settings.stream = std::string(t[i + 1]);
    } else if (t[i] == "skeleton") {
      Result<CharacterFile> skeleton = LoadCharacter(resolve(t[i + 1]), SkeletonOnly());
      if (!skeleton) return reader.Fail(what + " skeleton: " + skeleton.message());
      listener.settings.skeleton = std::make_shared<const Skeleton>(std::move(skeleton->skeleton));
      listener.settings.skeleton_file = std::string(t[i + 1]);
    } else {
      listener.settings.options.emplace_back(t[i], t[i + 1]);
    }
  }
  // The protocol judges its own settings now, so the error names this line.
  if (Result<std::unique_ptr<IngressDecoder>> decoder = (*kind)->make(listener.settings); !decoder) {
    return reader.Fail(what + ": " + decoder.message());
  }
  return listener;
}

// A destination's `ttl N` (0 to 255) or `interface IF`, for a multicast group only (AddGroup).
Status ParseMulticastSetting(std::string_view setting, const std::string& value, std::optional<MulticastGroup>& group) {
  if (!group) group.emplace();
  if (setting == "ttl") {
    long long ttl = 0;
    if (!ParseInt(value, ttl) || ttl < 0 || ttl > 255) return MakeError("ttl must be a whole number from 0 to 255, not " + Quoted(value));
    group->ttl = static_cast<uint8_t>(ttl);
    return Ok{};
  }
  if (Result<unsigned> index = net::InterfaceIndex(value); !index) return index.error();
  group->interface = value;
  return Ok{};
}

// The settings of a destination line that gave some, once its address is known.
Status AddGroup(ServerConfig& config, const net::Endpoint& address, std::optional<MulticastGroup> group) {
  if (!group) return Ok{};
  if (!address.is_multicast()) {
    return MakeError("ttl and interface are for a multicast group (224.0.0.0/4 or ff00::/8), not " + Quoted(address.ToString()));
  }
  group->address = address;
  config.groups.push_back(std::move(*group));
  return Ok{};
}

// `destination dds topic T stream S character C [qos reliable|best-effort] [history N] [domain D]`: frames
// published on a DDS topic rather than sent to an address; a destination and its sink.
Status ParseDdsDestination(const TextReader& reader, const std::vector<std::string_view>& t, ServerConfig& config) {
  const std::string form = "expected `destination dds topic NAME stream NAME|* character NAME [qos reliable|best-effort] [history N] [domain D]`";
  engine::Destination d;
  d.format = FindOutputFormat("dds").value();
  d.address = engine::SinkAddress(static_cast<uint16_t>(config.sinks.size() + 1));
  SinkSetup sink;
  for (size_t i = 2; i < t.size(); i += 2) {
    if (i + 1 >= t.size()) return reader.Fail("destination dds: " + Quoted(t[i]) + " needs a value");
    const std::string_view k = t[i], value = t[i + 1];
    long long n = 0;
    if (k == "topic") {
      sink.topic = std::string(value);
    } else if (k == "stream") {
      d.stream = std::string(value);
    } else if (k == "character" || k == "rig") {
      sink.character = std::string(value);
    } else if (k == "qos") {
      if (value != "reliable" && value != "best-effort") return reader.Fail("destination dds: expected `qos reliable|best-effort`, not " + Quoted(value));
      sink.reliable = value == "reliable";
    } else if (k == "history") {
      if (!ParseInt(value, n) || n < 1 || n > 1000) return reader.Fail("destination dds: history is 1 to 1000 samples, not " + Quoted(value));
      sink.history = static_cast<uint32_t>(n);
    } else if (k == "domain") {
      // DDS maps domains to ports: 232 is the last whose ports fit in 16 bits.
      if (!ParseInt(value, n) || n < 0 || n > 232) return reader.Fail("destination dds: domain is 0 to 232, not " + Quoted(value));
      sink.domain = static_cast<uint32_t>(n);
    } else {
      return reader.Fail("destination dds: unknown setting " + Quoted(k) + " (topic, stream, character, qos, history, domain)");
    }
  }
  if (sink.topic.empty() || d.stream.empty() || sink.character.empty()) return reader.Fail(form);
  if (!config.characters.count(sink.character)) return reader.Fail("destination dds: no character named " + Quoted(sink.character));
  d.character = sink.character;
  config.sinks.push_back({d.address, d.format, std::move(sink)});
  config.destinations.push_back(std::move(d));
  return Ok{};
}

}  // namespace

std::vector<Listener> ServerConfig::DefaultListeners() {
  std::vector<Listener> listeners;
  for (const ListenerKind& kind : ListenerKinds()) {
    if (!kind.on_by_default) continue;
    const std::string port = std::to_string(kind.default_port);
    listeners.push_back({&kind, "127.0.0.1:" + port, {}});
    listeners.push_back({&kind, "[::1]:" + port, {}});
  }
  return listeners;
}

std::vector<Listener> ServerConfig::EphemeralListeners() {
  std::vector<Listener> listeners;
  for (const ListenerKind& kind : ListenerKinds()) {
    if (kind.on_by_default) listeners.push_back({&kind, "127.0.0.1:0", {}});
  }
  return listeners;
}

Status ServerConfig::Listen(std::string_view kind_name, const std::vector<std::string>& addresses, const ListenerSettings& settings) {
  Result<const ListenerKind*> kind = FindListenerKind(kind_name);
  if (!kind) return kind.error();
  for (const std::string& address : addresses) {
    if (Result<net::Endpoint> e = ParseListenAddress(**kind, address); !e) return e.error();
  }
  std::erase_if(listeners, [&](const Listener& l) { return l.kind == *kind; });
  for (const std::string& address : addresses) listeners.push_back({*kind, address, settings});
  return Ok{};
}

std::vector<std::string> ServerConfig::AddressesOf(std::string_view kind) const {
  std::vector<std::string> addresses;
  for (const Listener& l : listeners) {
    if (l.kind->name == kind) addresses.push_back(l.address);
  }
  return addresses;
}

ServerConfig DefaultServerConfig() {
  // Parsed once per process: every configuration (and every SIGHUP reload) starts from them, and the
  // skeletons are immutable, so all share them.
  static const auto builtins = [] {
    std::map<std::string, std::shared_ptr<const Skeleton>> characters;
    for (const std::string& name : BuiltinCharacterNames()) {
      Result<CharacterFile> character = LoadCharacter(name, SkeletonOnly());
      // The built-in characters are tested; one that fails to parse is a build defect, not a user error.
      if (character) characters[name] = std::make_shared<const Skeleton>(std::move(character->skeleton));
    }
    return characters;
  }();
  ServerConfig config;
  for (const auto& [name, skeleton] : builtins) config.characters[name] = skeleton;
  return config;
}

namespace {

// The lines of `text` into `config`.
Status ParseLines(ServerConfig& config, std::string_view text, const std::string& path) {
  const std::filesystem::path base = std::filesystem::path(path).parent_path();
  auto resolve = [&](std::string_view file) {
    const std::filesystem::path p(std::string{file});
    return (p.is_absolute() || base.empty() ? p : base / p).string();
  };
  std::vector<const ListenerKind*> listed;
  TextReader reader(text, path);
  while (reader.NextLine()) {
    const std::vector<std::string_view>& t = reader.tokens();
    const std::string_view key = t[0];
    auto expect = [&](size_t count, const char* form) -> Status {
      if (t.size() != count) return reader.Fail("expected `" + std::string(form) + "`");
      return Ok{};
    };
    if (key == "listen") {
      Result<Listener> listener = ParseListen(reader, t, resolve);
      if (!listener) return listener.error();
      // The first line of a kind replaces its defaults.
      if (std::find(listed.begin(), listed.end(), listener->kind) == listed.end()) {
        listed.push_back(listener->kind);
        std::erase_if(config.listeners, [&](const Listener& l) { return l.kind == listener->kind; });
      }
      config.listeners.push_back(std::move(*listener));
    } else if (key == "character" || key == "rig") {
      if (Status s = expect(3, "character NAME FILE"); !s) return s.error();
      const std::string file = resolve(t[2]);
      Result<CharacterFile> skeleton = LoadCharacter(file, SkeletonOnly());
      if (!skeleton) return reader.Fail("character " + Quoted(t[1]) + ": " + skeleton.message());
      config.characters[std::string(t[1])] = std::make_shared<const Skeleton>(std::move(skeleton->skeleton));
      config.character_files[std::string(t[1])] = {file, skeleton->format};
    } else if (key == "stream") {
      if (t.size() != 4 || t[2] != "skeleton") return reader.Fail("expected `stream NAME skeleton CHARACTER`");
      if (!config.characters.count(std::string(t[3]))) {
        return reader.Fail("stream " + Quoted(t[1]) + ": no character named " + Quoted(t[3]) + " (define it with `character` first)");
      }
      config.stream_skeletons[std::string(t[1])] = std::string(t[3]);
    } else if (key == "allow") {
      std::vector<net::AddressRange>* list = t.size() < 2            ? nullptr
                                             : t[1] == "sources"     ? &config.allow_sources
                                             : t[1] == "subscribers" ? &config.allow_subscribers
                                             : t[1] == "takeover"    ? &config.takeover
                                                                     : nullptr;
      if (list == nullptr || t.size() < 3) return reader.Fail("expected `allow sources|subscribers|takeover RANGE...` (e.g. 10.0.0.0/8)");
      for (size_t i = 2; i < t.size(); ++i) {
        Result<net::AddressRange> range = net::AddressRange::Parse(t[i]);
        if (!range) return reader.Fail("allow " + std::string(t[1]) + ": " + range.message());
        list->push_back(*range);
      }
    } else if (key == "timecode") {
      Result<std::optional<timing::TimecodeRate>> rate = ParseTimecodeSetting({t.begin() + 1, t.end()});
      if (!rate) return reader.Fail("timecode: " + rate.message());
      config.timecode = *rate;
    } else if (key == "publish_every_frame") {
      if (t.size() != 2 || (t[1] != "on" && t[1] != "off")) return reader.Fail("expected `publish_every_frame on|off`");
      config.publish_every_frame = t[1] == "on";
    } else if (key == "key") {
      if (Status s = expect(2, "key FILE"); !s) return s.error();
      Result<SharedKey> shared = SharedKey::Load(resolve(t[1]));
      if (!shared) return reader.Fail("key: " + shared.message());
      config.key = *shared;
    } else if (key == "validate_addresses") {
      if (t.size() != 2 || (t[1] != "on" && t[1] != "off")) return reader.Fail("expected `validate_addresses on|off`");
      config.validate_addresses = t[1] == "on";
    } else if (key == "destination" && t.size() > 1 && t[1] == "dds") {
      if (Status s = ParseDdsDestination(reader, t, config); !s) return s.error();
    } else if (key == "destination") {
      engine::Destination d;
      d.format = &DefaultOutputFormat();
      const std::string address(t.size() > 1 ? t[1] : "");
      std::string character;
      std::optional<MulticastGroup> group;
      for (size_t i = 2; i < t.size(); ++i) {
        const std::string_view k = t[i];
        if (k == "no-align") {
          d.retarget.align_rest_pose = false;
          continue;
        }
        if (k == "delivery") {
          // The rest of the line: `delivery clock 90 delay 1 smooth` (timing/delivery.h).
          std::vector<std::string_view> words(t.begin() + static_cast<ptrdiff_t>(i) + 1, t.end());
          if (words.empty()) return reader.Fail("destination: `delivery` needs a mode (latest, clock RATE [delay FRAMES], predict FRAMES)");
          Result<timing::Delivery> delivery = timing::ParseDelivery(words);
          if (!delivery) return reader.Fail("destination delivery: " + delivery.message());
          d.delivery = *delivery;
          break;
        }
        if (i + 1 >= t.size()) return reader.Fail("destination: " + Quoted(k) + " needs a value");
        const std::string value(t[++i]);
        if (k == "stream") d.stream = value;
        else if (k == "character" || k == "rig") character = value;
        else if (k == "preset") d.retarget.preset = value;
        else if (k == "format") {
          Result<const OutputFormat*> format = FindOutputFormat(value);
          if (!format) return reader.Fail("destination: " + format.message());
          if ((*format)->open_sink != nullptr) return reader.Fail("destination: format " + Quoted(value) + " has a line of its own (`destination " + value + " ...`)");
          d.format = *format;
        } else if (k == "contacts") {
          if (value != "on" && value != "off") return reader.Fail("destination: expected `contacts on|off`, not " + Quoted(value));
          d.retarget.contacts = value == "on";
        } else if (k == "contact-blend") {
          char* end = nullptr;
          const double seconds = std::strtod(value.c_str(), &end);
          if (end == value.c_str() || *end != '\0' || !(seconds >= 0) || seconds > kMaxContactBlendSeconds) {
            return reader.Fail("destination: contact-blend must be seconds from 0 to " + std::to_string(static_cast<int>(kMaxContactBlendSeconds)) +
                               ", not " + Quoted(value));
          }
          d.retarget.contact_blend_seconds = seconds;
        } else if (k == "map") {
          Result<std::string> map = ReadFile(resolve(value));
          if (!map) return reader.Fail("destination map: " + map.message());
          d.retarget.joint_map = std::move(*map);
        } else if (k == "ttl" || k == "interface") {
          if (Status s = ParseMulticastSetting(k, value, group); !s) return reader.Fail("destination: " + s.message());
        } else {
          return reader.Fail("destination: unknown setting " + Quoted(k) + " (stream, character, format, preset, map, no-align, contacts, contact-blend, ttl, interface, delivery)");
        }
      }
      if (address.empty() || d.stream.empty() || character.empty()) {
        return reader.Fail(
            "expected `destination HOST:PORT stream NAME|* character NAME [format " + OutputFormatNames() +
            "] [preset P | map FILE] [no-align] [contacts on|off] [contact-blend S] [ttl N] [interface IF] [delivery MODE...]`");
      }
      Result<net::Endpoint> resolved = net::Endpoint::Parse(address);
      if (!resolved) return reader.Fail("destination: " + resolved.message());
      if (resolved->port() == 0 || resolved->is_unspecified()) {
        return reader.Fail("destination: " + Quoted(address) + " is not an address frames can be sent to");
      }
      d.address = *resolved;
      if (Status s = AddGroup(config, d.address, std::move(group)); !s) return reader.Fail("destination: " + s.message());
      if (!config.characters.count(character)) return reader.Fail("destination: no character named " + Quoted(character));
      d.character = character;
      if (!d.retarget.preset.empty() && !d.retarget.joint_map.empty()) {
        return reader.Fail("destination: preset and map cannot be used together");
      }
      config.destinations.push_back(std::move(d));
    } else {
      struct Setting {
        const char* name;
        uint32_t ServerConfig::*field;
        uint32_t lowest;
      };
      static constexpr Setting kSettings[] = {
          {"stream_timeout_ms", &ServerConfig::stream_timeout_ms, 1},
          {"stream_forget_ms", &ServerConfig::stream_forget_ms, 1},
          {"max_streams", &ServerConfig::max_streams, 1},
          {"heartbeat_interval_ms", &ServerConfig::heartbeat_interval_ms, 1},
          {"subscription_expiry_ms", &ServerConfig::subscription_expiry_ms, 1},
          {"max_subscriptions", &ServerConfig::max_subscriptions, 0},
          {"max_subscriptions_per_address", &ServerConfig::max_subscriptions_per_address, 0},
          {"subscribe_requests_per_second", &ServerConfig::subscribe_requests_per_second, 1},
          {"max_output_joints", &ServerConfig::max_output_joints, 1},
          {"max_builds_per_host", &ServerConfig::max_builds_per_host, 1},
          {"max_clock_joint_rate", &ServerConfig::max_clock_joint_rate, 0},
          {"max_clock_joint_rate_per_host", &ServerConfig::max_clock_joint_rate_per_host, 0},
          {"receive_batch", &ServerConfig::receive_batch, 1},
          {"stats_interval_ms", &ServerConfig::stats_interval_ms, 10},
          {"token_period_ms", &ServerConfig::token_period_ms, 1000},
          {"key_freshness_ms", &ServerConfig::key_freshness_ms, 100},
      };
      const Setting* setting = nullptr;
      for (const Setting& s : kSettings) {
        if (key == s.name) setting = &s;
      }
      if (setting == nullptr) return reader.Fail("unknown setting " + Quoted(key));
      if (Status s = expect(2, (std::string(setting->name) + " VALUE").c_str()); !s) return s.error();
      Result<uint32_t> value = ParseMilliseconds(reader, t[1], setting->lowest);
      if (!value) return value.error();
      config.*(setting->field) = *value;
    }
  }
  return Ok{};
}

}  // namespace

Result<std::optional<timing::TimecodeRate>> ParseTimecodeSetting(std::span<const std::string_view> words) {
  const bool drop = words.size() == 2 && words[1] == "drop";
  if (words.size() == 1 && words[0] == "off") return std::optional<timing::TimecodeRate>();
  if (words.empty() || words.size() > 2 || (words.size() == 2 && !drop)) {
    return MakeError("expected RATE [drop] (23.976, 24, 25, 29.97, 30, 50, 59.94, 60; drop at 29.97 and 59.94) or off");
  }
  Result<timing::TimecodeRate> rate = timing::ParseTimecodeRate(words[0], drop);
  if (!rate) return rate.error();
  return std::optional<timing::TimecodeRate>(*rate);
}

Result<ServerConfig> ParseServerConfig(std::string_view text, const std::string& path) {
  ServerConfig config = DefaultServerConfig();
  config.source = path;
  if (Status s = ParseLines(config, text, path); !s) return s.error();
  if (config.receive_batch > 1024) return MakeError(path + ": receive_batch is at most 1024");
  if (config.subscription_expiry_ms <= config.heartbeat_interval_ms) {
    return MakeError(path + ": subscription_expiry_ms must be longer than heartbeat_interval_ms");
  }
  if (config.listeners.empty()) return MakeError(path + ": nothing to listen on");
  return config;
}

Status AddDestinations(ServerConfig& config, std::string_view lines, const std::string& where) {
  std::string text;
  for (size_t start = 0; start <= lines.size();) {
    const size_t end = std::min(lines.find(';', start), lines.size());
    text += "destination " + std::string(lines.substr(start, end - start)) + "\n";
    start = end + 1;
  }
  return ParseLines(config, text, where);
}

Result<ServerConfig> LoadServerConfig(const std::string& path) {
  Result<std::string> text = ReadFile(path);
  if (!text) return text.error();
  return ParseServerConfig(*text, path);
}

}  // namespace animera::server
