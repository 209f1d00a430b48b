// SPDX-License-Identifier: MIT
//
// OSC and VMC: any bytes as one UDP datagram.
//   1. osc::Read, every argument of every message taken with the reader of its tag (which must then
//      succeed), and a datagram that is a single message (no bundle, no 'c' argument, whose high bytes
//      the format ignores) written again with osc::Writer must come out byte for byte the same: the
//      writer is checked against the reader.
//   2. The engine's admission of it (a primed engine, fixtures.h: the one of earlier inputs when this
//      one is not valid OSC, else a new one: PrimedReuse): the datagram from the primed sender through
//      both ways a VMC listener reads bones (the normalised humanoid, and a configured skeleton), the
//      builds it starts run at once, and, when it was valid OSC, a Tick past every timeout. A decoder
//      drops a datagram that is not valid OSC before it looks at its sender, so only those leave both
//      decoders and the engine as primed.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "fuzz/engine_driver.h"
#include "fuzz/fixtures.h"
#include "protocols/osc/osc.h"

namespace animera::fuzz {
namespace {

[[noreturn]] void Mismatch(const char* what, char tag) {
  std::fprintf(stderr, "vmc_fuzz: %s (tag '%c')\n", what, tag);
  std::abort();
}

volatile uint64_t g_sink;

// Reads every argument with its own reader, and writes it to `w` (when given) as it was read.
void TakeArguments(osc::Arguments a, osc::Writer* w) {
  uint64_t sum = 0;
  while (a.remaining() > 0) {
    const char tag = a.next_tag();
    bool ok = false;
    switch (tag) {
      case 'i': { int32_t v; ok = a.NextInt(v); sum += static_cast<uint32_t>(v); if (ok && w) w->AddInt(v); break; }
      case 'f': { float v; ok = a.NextFloat(v); uint32_t u; std::memcpy(&u, &v, 4); sum += u; if (ok && w) w->AddFloat(v); break; }
      case 's': { std::string_view v; ok = a.NextString(v); for (char c : v) sum += static_cast<uint8_t>(c); if (ok && w) w->AddString(v); break; }
      case 'S': { std::string_view v; ok = a.NextSymbol(v); for (char c : v) sum += static_cast<uint8_t>(c); if (ok && w) w->AddSymbol(v); break; }
      case 'b': { std::span<const uint8_t> v; ok = a.NextBlob(v); for (uint8_t c : v) sum += c; if (ok && w) w->AddBlob(v); break; }
      case 'h': { int64_t v; ok = a.NextInt64(v); sum += static_cast<uint64_t>(v); if (ok && w) w->AddInt64(v); break; }
      case 't': { osc::TimeTag v; ok = a.NextTimeTag(v); sum += v; if (ok && w) w->AddTimeTag(v); break; }
      case 'd': { double v; ok = a.NextDouble(v); uint64_t u; std::memcpy(&u, &v, 8); sum += u; if (ok && w) w->AddDouble(v); break; }
      case 'c': { char v; ok = a.NextChar(v); sum += static_cast<uint8_t>(v); if (ok && w) w->AddChar(v); break; }
      case 'r': { uint32_t v; ok = a.NextRgba(v); sum += v; if (ok && w) w->AddRgba(v); break; }
      case 'm': { uint32_t v; ok = a.NextMidi(v); sum += v; if (ok && w) w->AddMidi(v); break; }
      case 'T': case 'F': { bool v; ok = a.NextBool(v); sum += v; break; }
      case 'N': ok = a.NextNil(); break;
      case 'I': ok = a.NextInfinitum(); break;
      case '[': ok = a.NextArrayBegin(); break;
      case ']': ok = a.NextArrayEnd(); break;
      default: Mismatch("a validated message has an unknown tag", tag);
    }
    if (!ok) Mismatch("the reader of the next tag refused its argument", tag);
  }
  if (a.Skip()) Mismatch("Skip succeeded with no argument left", '-');
  g_sink = sum;
}

void ReadOsc(std::span<const uint8_t> bytes) {
  size_t messages = 0;
  const osc::ReadStatus status = osc::Read(bytes, [&](const osc::Message& m, osc::Arguments a) {
    ++messages;
    if (m.address.empty() || m.address[0] != '/') Mismatch("a message address that does not start with '/'", '-');
    osc::Arguments skipped = a;
    while (skipped.remaining() > 0) {
      if (!skipped.Skip()) Mismatch("Skip refused an argument", skipped.next_tag());
    }
    TakeArguments(a, nullptr);
  });
  if (status.ok() != osc::Validate(bytes).ok()) Mismatch("Read and Validate disagree", '-');
  if (!status.ok()) {
    if (messages != 0) Mismatch("an invalid datagram delivered messages", '-');
    if (status.offset > bytes.size()) Mismatch("a fault offset past the end", '-');
    return;
  }
  if (messages > osc::kMaxMessages) Mismatch("more messages than kMaxMessages", '-');
  // A lone message, written again, is the same bytes.
  if (bytes.empty() || bytes[0] != '/') return;
  std::vector<uint8_t> buffer(bytes.size() + 64);
  osc::Writer w(buffer);
  bool lone = true;
  osc::Read(bytes, [&](const osc::Message& m, osc::Arguments a) {
    if (m.type_tags.find('c') != std::string_view::npos) {
      lone = false;
      return;
    }
    w.BeginMessage(m.address, m.type_tags);
    TakeArguments(a, &w);
    w.EndMessage();
  });
  if (!lone) return;
  if (w.overflowed()) Mismatch("writing a message again overflowed a buffer larger than it", '-');
  if (w.size() != bytes.size() || std::memcmp(w.bytes().data(), bytes.data(), bytes.size()) != 0) {
    Mismatch("a message written again differs from what was read", '-');
  }
}

}  // namespace
}  // namespace animera::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace animera;
  if (size > kMaxDatagram) return -1;  // no UDP datagram is larger
  const std::span<const uint8_t> bytes(data, size);
  bool valid = false;
  {
    const fuzz::AlignedCopy copy(bytes);
    fuzz::ReadOsc(copy.bytes());
    valid = osc::Validate(copy.bytes()).ok();
  }
  static fuzz::PrimedReuse<fuzz::PrimedVmcEngine> engines;
  fuzz::PrimedVmcEngine& primed = engines.Get(/*inert=*/!valid);
  primed.driver.Receive(primed.humanoid, bytes, fuzz::VmcSenderAddress());
  primed.driver.Receive(primed.model, bytes, fuzz::VmcSenderAddress());
  engines.Done();
  return 0;
}
