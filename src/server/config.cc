// SPDX-License-Identifier: MIT
#include "server/config.h"

#include <filesystem>
#include <limits>
#include <map>

#include "base/text_reader.h"
#include "io/formats.h"

namespace animera::server {
namespace {

Result<uint32_t> ParseMilliseconds(const TextReader& reader, std::string_view token, uint32_t lowest) {
  long long value = 0;
  if (!ParseInt(token, value) || value < lowest || value > std::numeric_limits<uint32_t>::max()) {
    return reader.Fail("expected a whole number of at least " + std::to_string(lowest) + ", not " + Quoted(token));
  }
  return static_cast<uint32_t>(value);
}

}  // namespace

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

Result<ServerConfig> ParseServerConfig(std::string_view text, const std::string& path) {
  ServerConfig config = DefaultServerConfig();
  config.source = path;
  const std::filesystem::path base = std::filesystem::path(path).parent_path();
  auto resolve = [&](std::string_view file) {
    const std::filesystem::path p(std::string{file});
    return (p.is_absolute() || base.empty() ? p : base / p).string();
  };
  bool listed_ingress = false, listed_subscribers = false, listed_vmc = false;
  TextReader reader(text, path);
  while (reader.NextLine()) {
    const std::vector<std::string_view>& t = reader.tokens();
    const std::string_view key = t[0];
    auto expect = [&](size_t count, const char* form) -> Status {
      if (t.size() != count) return reader.Fail("expected `" + std::string(form) + "`");
      return Ok{};
    };
    if (key == "listen" && t.size() >= 2 && t[1] == "vmc") {
      if (t.size() < 3) return reader.Fail("expected `listen vmc HOST:PORT [stream NAME] [skeleton FILE]`");
      VmcListener listener;
      listener.address = std::string(t[2]);
      if (Result<net::Endpoint> e = net::Endpoint::Parse(listener.address); !e) return reader.Fail("listen vmc: " + e.message());
      for (size_t i = 3; i < t.size(); i += 2) {
        if (i + 1 >= t.size()) return reader.Fail("listen vmc: " + Quoted(t[i]) + " needs a value");
        if (t[i] == "stream") {
          listener.stream = std::string(t[i + 1]);
        } else if (t[i] == "skeleton") {
          Result<CharacterFile> skeleton = LoadCharacter(resolve(t[i + 1]), SkeletonOnly());
          if (!skeleton) return reader.Fail("listen vmc skeleton: " + skeleton.message());
          listener.skeleton = std::make_shared<const Skeleton>(std::move(skeleton->skeleton));
        } else {
          return reader.Fail("listen vmc: unknown setting " + Quoted(t[i]) + " (stream, skeleton)");
        }
      }
      if (!listed_vmc) config.vmc.clear(), listed_vmc = true;
      config.vmc.push_back(std::move(listener));
    } else if (key == "listen") {
      if (Status s = expect(3, "listen ingress|subscribers|vmc HOST:PORT"); !s) return s.error();
      std::vector<std::string>* list = t[1] == "ingress" ? &config.ingress : t[1] == "subscribers" ? &config.subscribers : nullptr;
      if (list == nullptr) return reader.Fail("listen takes `ingress`, `subscribers` or `vmc`, not " + Quoted(t[1]));
      bool& listed = t[1] == "ingress" ? listed_ingress : listed_subscribers;
      if (Result<net::Endpoint> e = net::Endpoint::Parse(t[2]); !e) return reader.Fail("listen " + std::string(t[1]) + ": " + e.message());
      if (!listed) list->clear(), listed = true;
      list->emplace_back(t[2]);
    } else if (key == "character" || key == "rig") {
      if (Status s = expect(3, "character NAME FILE"); !s) return s.error();
      Result<CharacterFile> skeleton = LoadCharacter(resolve(t[2]), SkeletonOnly());
      if (!skeleton) return reader.Fail("character " + Quoted(t[1]) + ": " + skeleton.message());
      config.characters[std::string(t[1])] = std::make_shared<const Skeleton>(std::move(skeleton->skeleton));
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
    } else if (key == "destination") {
      engine::Destination d;
      const std::string address(t.size() > 1 ? t[1] : "");
      std::string character;
      for (size_t i = 2; i < t.size(); ++i) {
        const std::string_view k = t[i];
        if (k == "no-align") {
          d.align_rest_pose = false;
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
        else if (k == "preset") d.preset = value;
        else if (k == "format") {
          Result<OutputFormat> format = ParseOutputFormat(value);
          if (!format) return reader.Fail("destination: " + format.message());
          d.format = *format;
        } else if (k == "map") {
          Result<std::string> map = ReadFile(resolve(value));
          if (!map) return reader.Fail("destination map: " + map.message());
          d.joint_map = std::move(*map);
        } else {
          return reader.Fail("destination: unknown setting " + Quoted(k) + " (stream, character, format, preset, map, no-align, delivery)");
        }
      }
      if (address.empty() || d.stream.empty() || character.empty()) {
        return reader.Fail(
            "expected `destination HOST:PORT stream NAME|* character NAME [format native|vmc] [preset P | map FILE] [no-align] "
            "[delivery MODE...]`");
      }
      Result<net::Endpoint> resolved = net::Endpoint::Parse(address);
      if (!resolved) return reader.Fail("destination: " + resolved.message());
      if (resolved->port() == 0 || resolved->is_unspecified()) {
        return reader.Fail("destination: " + Quoted(address) + " is not an address frames can be sent to");
      }
      d.address = *resolved;
      if (!config.characters.count(character)) return reader.Fail("destination: no character named " + Quoted(character));
      d.character = character;
      if (!d.preset.empty() && !d.joint_map.empty()) return reader.Fail("destination: preset and map cannot be used together");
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
          {"receive_batch", &ServerConfig::receive_batch, 1},
          {"stats_interval_ms", &ServerConfig::stats_interval_ms, 10},
          {"token_period_ms", &ServerConfig::token_period_ms, 1000},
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
  if (config.receive_batch > 1024) return MakeError(path + ": receive_batch is at most 1024");
  if (config.subscription_expiry_ms <= config.heartbeat_interval_ms) {
    return MakeError(path + ": subscription_expiry_ms must be longer than heartbeat_interval_ms");
  }
  if (config.ingress.empty() || config.subscribers.empty()) return MakeError(path + ": nothing to listen on");
  return config;
}

Result<ServerConfig> LoadServerConfig(const std::string& path) {
  Result<std::string> text = ReadFile(path);
  if (!text) return text.error();
  return ParseServerConfig(*text, path);
}

Result<net::Endpoint> ParseVmcAddress(std::string_view text) {
  // "[v6]" and "host" lack a port; "[v6]:port" and "host:port" have one.
  const bool bracketed = !text.empty() && text[0] == '[';
  const bool has_port = bracketed ? text.find("]:") != std::string_view::npos : text.find(':') != std::string_view::npos;
  if (has_port) return net::Endpoint::Parse(text);
  return net::Endpoint::Parse(std::string(text) + ":" + std::to_string(kDefaultVmcPort));
}

}  // namespace animera::server
