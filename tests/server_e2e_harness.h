// SPDX-License-Identifier: MIT
//
// For the server's end-to-end tests (server_e2e_*_test.cc): the running server, a subscription to it,
// and the built-in characters.
#pragma once

#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "client/subscriber.h"
#include "io/formats.h"
#include "loopback.h"
#include "test_support.h"

namespace animera::server_e2e_harness {

using test::RunningServer;

inline Result<client::Subscriber> SubscribeTo(const RunningServer& server, const std::string& stream, const std::string& rig,
                                       std::optional<Skeleton> inline_target = std::nullopt) {
  SubscriptionRequest request;
  request.stream = stream;
  request.character = rig;
  request.target = std::move(inline_target);
  return client::Subscriber::Subscribe(server.subscribers(), request);
}

inline Skeleton Builtin(const std::string& file) { return std::move(LoadCharacter(test::BuiltinCharacter(file), SkeletonOnly()).value().skeleton); }

}  // namespace animera::server_e2e_harness
