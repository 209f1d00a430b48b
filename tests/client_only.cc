// SPDX-License-Identifier: MIT
//
// What an engine plugin builds: a program on the client library alone. tests/CMakeLists.txt links it to
// animera_client and nothing else, and client.link_closure reads the linker's map of it. It announces a
// skeleton, sends a frame, and subscribes where no server listens, so Sender and Subscriber are linked
// in whole; it exits 0 when each did what it should.
#include <chrono>
#include <cstdio>

#include "client/sender.h"
#include "client/subscriber.h"
#include "net/endpoint.h"
#include "protocols/control.h"
#include "rig/skeleton.h"

namespace animera {
namespace {

int Fail(const char* what, const std::string& message) {
  std::fprintf(stderr, "client_only: %s: %s\n", what, message.c_str());
  return 1;
}

int Run() {
  SkeletonBuilder builder("probe");
  builder.Add("Hips", "", Vec3(0.0f, 1.0f, 0.0f));
  builder.Add("Spine", "Hips", Vec3(0.0f, 0.1f, 0.0f));
  const Result<Skeleton> skeleton = builder.Build();
  if (!skeleton) return Fail("skeleton", skeleton.message());

  // The discard port: nothing answers, and a refusal the socket reports later is a counted send failure.
  const net::Endpoint nowhere = net::Endpoint::LoopbackV4(9);
  Result<client::Sender> sender = client::Sender::Open(nowhere, "probe");
  if (!sender) return Fail("open", sender.message());
  if (const Status announced = sender->Announce(*skeleton); !announced) return Fail("announce", announced.message());
  const Quat rotations[] = {kIdentityQuat, kIdentityQuat};
  const client::SendStatus sent = sender->SendFrame(rotations, Vec3(0.0f), 1);
  if (!sent && sent.kind() != client::SendStatus::Kind::kSystem) return Fail("send", "the frame was not built");
  if (sender->sequence() != 1) return Fail("send", "the sequence did not advance");

  client::SubscriberOptions options;
  options.ack_timeout = std::chrono::milliseconds(200);
  SubscriptionRequest request;
  request.stream = "probe";
  request.character = "humanik";
  const Result<client::Subscriber> subscriber = client::Subscriber::Subscribe(nowhere, request, options);
  if (subscriber) return Fail("subscribe", "subscribed where no server listens");
  std::printf("client_only: sent frame 1; the subscription where no server listens failed: %s\n",
              subscriber.message().c_str());
  return 0;
}

}  // namespace
}  // namespace animera

int main() { return animera::Run(); }
