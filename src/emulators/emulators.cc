// SPDX-License-Identifier: MIT
#include "emulators/emulator.h"

#include "emulators/axis.h"
#include "emulators/mocopi.h"
#include "emulators/rokoko.h"
#include "emulators/xsens.h"
#include "emulators/natnet.h"

namespace animera::emulators {
namespace {

// One row per emulated system, named as its listener row is (protocols/registry/listeners.cc).
const EmulatorKind kEmulatorKinds[] = {
    {"mocopi", "Sony mocopi app: a skeleton definition, then frames of local rotations (UDP)", kMocopiPort, "mocopi",
     &MakeMocopi},
    {"xsens", "Xsens MVN: meta data, the T-pose, then a quaternion pose datagram per sample (UDP)", kXsensPort, "xsens", &MakeXsens},
    {"axis", "Noitom Axis Neuron: BVH broadcast frames, binary with displacement, every avatar by name (UDP)", kAxisPort,
     "axis", &MakeAxis},
    {"natnet", "OptiTrack Motive (NatNet 4.2): model definitions (and answers to a client's requests), then frames of global bones (UDP)",
     kNatNetDataPort, "natnet", &MakeNatNet},
    {"rokoko", "Rokoko Studio Live: JSON v3 scene frames of world rotations, LZ4-framed (UDP)", kRokokoPort, "rokoko",
     &MakeRokoko},
};

std::span<const EmulatorKind> Rows() { return kEmulatorKinds; }

}  // namespace

std::span<const EmulatorKind> EmulatorKinds() { return Rows(); }

Result<const EmulatorKind*> FindEmulator(std::string_view name) {
  std::string names;
  for (const EmulatorKind& k : Rows()) {
    if (k.name == name) return &k;
    names += (names.empty() ? "" : ", ") + std::string(k.name);
  }
  return MakeError("unknown system '" + std::string(name) + "' to play as (" + names + ")");
}

}  // namespace animera::emulators
