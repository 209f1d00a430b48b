// SPDX-License-Identifier: MIT
//
// The server's configuration file: what it accepts, and errors that name the file and the line.
#include <gtest/gtest.h>

#include <filesystem>

#include "net/address_range.h"
#include "server/config.h"
#include "protocols/registry/output_formats.h"

namespace animera::server {
namespace {

std::string ErrorOf(const std::string& text) {
  Result<ServerConfig> config = ParseServerConfig(text, "studio.conf");
  EXPECT_FALSE(config.ok()) << text;
  return config ? std::string() : config.message();
}

bool Mentions(const std::string& message, const std::string& part) { return message.find(part) != std::string::npos; }

constexpr const char* kListen = "listen ingress 127.0.0.1:47800\nlisten subscribers 127.0.0.1:47801\n";

TEST(ServerConfig, ReadsListenersDestinationsAndSettings) {
  Result<ServerConfig> config = ParseServerConfig(std::string(kListen) +
                                                      "destination [::1]:39539 stream * character unity format vmc\n"
                                                      "stream_timeout_ms 250\n",
                                                  "studio.conf");
  ASSERT_TRUE(config.ok()) << config.message();
  EXPECT_EQ(config->AddressesOf("ingress"), std::vector<std::string>{"127.0.0.1:47800"});
  ASSERT_EQ(config->destinations.size(), 1u);
  EXPECT_TRUE(config->destinations[0].address.is_v6());
  EXPECT_EQ(config->destinations[0].format, FindOutputFormat("vmc").value());
  EXPECT_EQ(config->stream_timeout_ms, 250u);
}

TEST(ServerConfig, ListenReplacesTheAddressesOfItsKindOnly) {
  Result<ServerConfig> config =
      ParseServerConfig(std::string(kListen) + "listen vmc 127.0.0.1:39600 stream performer\nlisten vmc 127.0.0.1:39601\n", "studio.conf");
  ASSERT_TRUE(config.ok()) << config.message();
  EXPECT_EQ(config->AddressesOf("vmc"), (std::vector<std::string>{"127.0.0.1:39600", "127.0.0.1:39601"}));
  ASSERT_TRUE(config->Listen("vmc", {"127.0.0.1"}).ok());  // as `serve --vmc-in 127.0.0.1` does
  EXPECT_EQ(config->AddressesOf("vmc"), std::vector<std::string>{"127.0.0.1"});
  EXPECT_EQ(config->AddressesOf("ingress"), std::vector<std::string>{"127.0.0.1:47800"});
  EXPECT_FALSE(config->Listen("vmc", {"127.0.0.1:notaport"}).ok());
  EXPECT_EQ(config->AddressesOf("vmc"), std::vector<std::string>{"127.0.0.1"}) << "a bad list changes nothing";
  EXPECT_FALSE(config->Listen("nosuch", {"127.0.0.1:1"}).ok());
  // With no file, the kinds that are on by default listen on both loopback addresses.
  EXPECT_EQ(DefaultServerConfig().AddressesOf("ingress"), (std::vector<std::string>{"127.0.0.1:47800", "[::1]:47800"}));
  EXPECT_TRUE(DefaultServerConfig().AddressesOf("vmc").empty());
}

TEST(ServerConfig, ABadListenAddressFailsOnItsLine) {
  const std::string message = ErrorOf("# studio\nlisten ingress 127.0.0.1:notaport\nlisten subscribers 127.0.0.1:0\n");
  EXPECT_TRUE(Mentions(message, "studio.conf:2:")) << message;
  EXPECT_TRUE(Mentions(message, "notaport")) << message;
}

TEST(ServerConfig, DestinationsAreCheckedAndResolvedWhenTheFileLoads) {
  for (const char* bad : {"destination 127.0.0.1:0 stream * character unity", "destination 0.0.0.0:9 stream * character unity",
                          "destination [::]:9 stream * character unity", "destination no-such-host.invalid:9 stream * character unity",
                          "destination 127.0.0.1:9 stream * character nobody"}) {
    const std::string message = ErrorOf(std::string(kListen) + bad + "\n");
    EXPECT_TRUE(Mentions(message, "studio.conf:3:")) << bad << ": " << message;
  }
  Result<ServerConfig> named = ParseServerConfig(std::string(kListen) + "destination localhost:9 stream * character unity\n", "studio.conf");
  ASSERT_TRUE(named.ok()) << named.message();
  EXPECT_TRUE(named->destinations[0].address.is_loopback()) << "resolved once, at load";
}

TEST(ServerConfig, ADestinationTakesContactsAndTheirBlend) {
  Result<ServerConfig> config = ParseServerConfig(std::string(kListen) +
                                                      "destination 127.0.0.1:9000 stream mocap character humanik contacts on contact-blend 0.2\n"
                                                      "destination 127.0.0.1:9001 stream mocap character humanik contacts off\n"
                                                      "destination 127.0.0.1:9002 stream mocap character humanik\n",
                                                  "studio.conf");
  ASSERT_TRUE(config.ok()) << config.message();
  ASSERT_EQ(config->destinations.size(), 3u);
  EXPECT_TRUE(config->destinations[0].retarget.contacts);
  EXPECT_EQ(config->destinations[0].retarget.contact_blend_seconds, 0.2);
  EXPECT_FALSE(config->destinations[1].retarget.contacts);
  EXPECT_EQ(config->destinations[2].retarget, RetargetOptions{});  // off by default
  for (const auto& [bad, says] : {std::pair{"contacts maybe", "contacts on|off"}, std::pair{"contact-blend -1", "contact-blend"},
                                  std::pair{"contact-blend soon", "'soon'"}}) {
    const std::string message = ErrorOf(std::string(kListen) + "destination 127.0.0.1:9 stream * character unity " + bad + "\n");
    EXPECT_TRUE(Mentions(message, "studio.conf:3:")) << bad << ": " << message;
    EXPECT_TRUE(Mentions(message, says)) << bad << ": " << message;
  }
}

TEST(ServerConfig, ADestinationTakesADeliveryAtTheEndOfItsLine) {
  Result<ServerConfig> config = ParseServerConfig(std::string(kListen) +
                                                      "destination 127.0.0.1:39539 stream * character unity format vmc delivery clock 90 delay 1.5 smooth\n"
                                                      "destination 127.0.0.1:9000 stream mocap character humanik delivery predict 1\n"
                                                      "destination 127.0.0.1:9001 stream mocap character humanik\n",
                                                  "studio.conf");
  ASSERT_TRUE(config.ok()) << config.message();
  ASSERT_EQ(config->destinations.size(), 3u);
  EXPECT_EQ(config->destinations[0].format, FindOutputFormat("vmc").value());
  EXPECT_EQ(config->destinations[0].delivery.mode, timing::DeliveryMode::kClock);
  EXPECT_EQ(config->destinations[0].delivery.rate_hz, 90);
  EXPECT_EQ(config->destinations[0].delivery.delay_frames, 1.5);
  EXPECT_TRUE(config->destinations[0].delivery.smooth);
  EXPECT_EQ(config->destinations[1].delivery, timing::PredictDelivery(1));
  EXPECT_EQ(config->destinations[2].delivery, timing::Delivery{});  // latest, the default
  for (const auto& [bad, says] : {std::pair{"delivery", "needs a mode"}, std::pair{"delivery clock", "needs a rate"},
                                  std::pair{"delivery clock 2000", "1 to 1000"}, std::pair{"delivery sometimes", "'sometimes'"},
                                  std::pair{"delivery clock 90 format vmc", "'format'"}}) {
    const std::string message = ErrorOf(std::string(kListen) + "# comment\ndestination 127.0.0.1:9 stream * character unity " + bad + "\n");
    EXPECT_TRUE(Mentions(message, "studio.conf:4:")) << bad << ": " << message;
    EXPECT_TRUE(Mentions(message, says)) << bad << ": " << message;
  }
}

TEST(ServerConfig, TimecodeIsOffByDefaultAndTakesARateAndDrop) {
  Result<ServerConfig> none = ParseServerConfig(kListen, "studio.conf");
  ASSERT_TRUE(none.ok()) << none.message();
  EXPECT_FALSE(none->timecode.has_value());
  Result<ServerConfig> df = ParseServerConfig(std::string(kListen) + "timecode 29.97 drop\n", "studio.conf");
  ASSERT_TRUE(df.ok()) << df.message();
  ASSERT_TRUE(df->timecode.has_value());
  EXPECT_EQ(*df->timecode, (timing::TimecodeRate{30000, 1001, true}));
  Result<ServerConfig> off = ParseServerConfig(std::string(kListen) + "timecode 25\ntimecode off\n", "studio.conf");
  ASSERT_TRUE(off.ok()) << off.message();
  EXPECT_FALSE(off->timecode.has_value());
  for (const char* bad : {"timecode", "timecode 25 drop", "timecode 48", "timecode 29.97 dropped", "timecode 30 drop extra"}) {
    const std::string message = ErrorOf(std::string(kListen) + bad + "\n");
    EXPECT_TRUE(Mentions(message, "studio.conf:3:")) << bad << ": " << message;
  }
  EXPECT_TRUE(Mentions(ErrorOf(std::string(kListen) + "timecode 25 drop\n"), "29.97 and 59.94"));
}

TEST(ServerConfig, AllowlistsAndStreamBounds) {
  Result<ServerConfig> config = ParseServerConfig(std::string(kListen) +
                                                      "allow sources 10.0.0.0/8 192.168.1.20\n"
                                                      "allow sources fd00::/8\n"
                                                      "allow subscribers 192.168.1.0/24\n"
                                                      "allow takeover 10.0.0.2\n"
                                                      "max_streams 8\nstream_forget_ms 5000\n",
                                                  "studio.conf");
  ASSERT_TRUE(config.ok()) << config.message();
  ASSERT_EQ(config->allow_sources.size(), 3u);
  EXPECT_EQ(config->allow_sources[2].ToString(), "fd00::/8");
  EXPECT_EQ(config->allow_subscribers.size(), 1u);
  EXPECT_EQ(config->takeover.size(), 1u);
  EXPECT_EQ(config->max_streams, 8u);
  EXPECT_EQ(config->stream_forget_ms, 5000u);
  for (const char* bad : {"allow sources 10.0.0.1/8", "allow sources example.com", "allow everyone 10.0.0.0/8", "allow sources",
                          "allow sources 10.0.0.0/33", "max_streams 0"}) {
    const std::string message = ErrorOf(std::string(kListen) + bad + "\n");
    EXPECT_TRUE(Mentions(message, "studio.conf:3:")) << bad << ": " << message;
  }
}

// What the web viewer may serve (serve --viewer draws the glTF ones as meshes): each `character`
// line's file, resolved from the configuration's directory, with the format that read it; a later
// line for the same name replaces it, and the built-in characters have none.
TEST(ServerConfig, RemembersEachCharactersFileAndFormat) {
  const std::string directory = std::string(ANIMERA_TEST_DATA_DIR) + "/characters";
  Result<ServerConfig> config = ParseServerConfig(std::string(kListen) +
                                                      "character hero ../formats/humanoid.skel\n"
                                                      "character suit avatar.fbx\n"
                                                      "character twice avatar.fbx\n"
                                                      "character twice ../formats/humanoid.skel\n",
                                                  directory + "/studio.conf");
  ASSERT_TRUE(config.ok()) << config.message();
  ASSERT_EQ(config->character_files.size(), 3u);
  EXPECT_EQ(config->character_files.at("hero").path, directory + "/../formats/humanoid.skel");
  EXPECT_EQ(config->character_files.at("hero").format, "skel");
  EXPECT_EQ(config->character_files.at("suit").path, directory + "/avatar.fbx");
  EXPECT_EQ(config->character_files.at("suit").format, "fbx");
  EXPECT_EQ(config->character_files.at("twice").format, "skel");
  EXPECT_EQ(config->character_files.count("humanik"), 0u);
  EXPECT_EQ(config->characters.count("humanik"), 1u);
}

TEST(ServerConfig, AGltfCharactersFileIsRecordedAsGltf) {
  if (!std::filesystem::exists(ANIMERA_AVATAR_GLTF)) GTEST_SKIP() << ANIMERA_AVATAR_GLTF << " is not installed (castle-game-engine-doc)";
  Result<ServerConfig> config = ParseServerConfig(std::string(kListen) + "character avatar " + ANIMERA_AVATAR_GLTF + "\n", "studio.conf");
  ASSERT_TRUE(config.ok()) << config.message();
  EXPECT_EQ(config->character_files.at("avatar").path, ANIMERA_AVATAR_GLTF);
  EXPECT_EQ(config->character_files.at("avatar").format, "gltf");
}

TEST(AddressRange, HoldsWhatItsPrefixSays) {
  const auto range = [](const char* text) { return net::AddressRange::Parse(text).value(); };
  const auto at = [](const char* text) { return net::Endpoint::Parse(text).value(); };
  EXPECT_TRUE(range("10.0.0.0/8").Contains(at("10.255.1.2:9")));
  EXPECT_FALSE(range("10.0.0.0/8").Contains(at("11.0.0.1:9")));
  EXPECT_TRUE(range("192.168.1.128/25").Contains(at("192.168.1.200:1")));
  EXPECT_FALSE(range("192.168.1.128/25").Contains(at("192.168.1.100:1")));
  EXPECT_TRUE(range("192.168.1.20").Contains(at("192.168.1.20:7")));
  EXPECT_FALSE(range("192.168.1.20").Contains(at("192.168.1.21:7")));
  EXPECT_TRUE(range("0.0.0.0/0").Contains(at("8.8.8.8:53")));
  EXPECT_FALSE(range("0.0.0.0/0").Contains(at("[::1]:53"))) << "families do not mix";
  EXPECT_TRUE(range("fd00::/8").Contains(at("[fd12::5]:1")));
  EXPECT_TRUE(range("::1").Contains(at("[::1]:1")));
  // A dual-stack socket reports IPv4 peers as ::ffff:a.b.c.d: they are IPv4 to a range.
  EXPECT_TRUE(range("127.0.0.0/8").Contains(at("[::ffff:127.0.0.9]:1")));
  EXPECT_TRUE(range("::ffff:10.0.0.0/104").Contains(at("10.1.2.3:1")));
  EXPECT_EQ(range("::ffff:10.0.0.0/104").ToString(), "10.0.0.0/8");
  for (const char* bad : {"10.0.0.1/8", "10.0.0.0/", "10.0.0.0/x", "[::1", "fd00::/129", "host.example", ""}) {
    EXPECT_FALSE(net::AddressRange::Parse(bad).ok()) << bad;
  }
}

TEST(Endpoint, KnowsLoopbackAndWildcardAddresses) {
  for (const char* text : {"127.0.0.1:1", "127.9.8.7:1", "[::1]:1", "[::ffff:127.0.0.1]:1"}) {
    EXPECT_TRUE(net::Endpoint::Parse(text)->is_loopback()) << text;
  }
  for (const char* text : {"10.0.0.1:1", "[fe80::1]:1", "0.0.0.0:1", "[::]:1", "128.0.0.1:1"}) {
    EXPECT_FALSE(net::Endpoint::Parse(text)->is_loopback()) << text;
  }
  EXPECT_TRUE(net::Endpoint::Parse("0.0.0.0:1")->is_unspecified());
  EXPECT_TRUE(net::Endpoint::Parse("[::]:1")->is_unspecified());
  EXPECT_FALSE(net::Endpoint::Parse("127.0.0.1:1")->is_unspecified());
}

}  // namespace
}  // namespace animera::server
