// SPDX-License-Identifier: MIT
//
// The server's configuration file: what it accepts, and errors that name the file and the line.
#include <gtest/gtest.h>

#include "server/config.h"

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
  EXPECT_EQ(config->ingress, std::vector<std::string>{"127.0.0.1:47800"});
  ASSERT_EQ(config->destinations.size(), 1u);
  EXPECT_TRUE(config->destinations[0].address.is_v6());
  EXPECT_EQ(config->destinations[0].format, OutputFormat::kVmc);
  EXPECT_EQ(config->stream_timeout_ms, 250u);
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
