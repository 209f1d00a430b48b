// SPDX-License-Identifier: MIT
#include "protocols/registry/output_formats.h"

#include "protocols/dds/encoder.h"
#include "protocols/dds/publisher.h"
#include "protocols/native/frame_encoder.h"
#include "protocols/vmc/encoder.h"

namespace animera {
namespace {

Result<std::unique_ptr<EgressEncoder>> MakeNative(const EncoderSetup& setup) { return native::MakeFrameEncoder(setup); }

// One row per format. `keyed`: whether a shared key tags the format's datagrams; VMC receivers
// (EVMC4U, VMC4UE, liblo) would reject the trailing tag. A VMC receiver (a Marionette) listens on 39539
// and expects Unity's humanoid, the built-in character "unity". DDS carries frames itself: each
// `destination dds` line gets a publisher (protocols/dds/publisher.h) rather than an address.
const OutputFormat kOutputFormats[] = {
    {"native", "TargetFrame, our FlatBuffers protocol (protocol/target_frame.fbs)", true, &MakeNative, "", 0, ""},
    {"vmc", "VMC: OSC bundles for Unity and Unreal receivers (docs/vmc.md)", false, &vmc::MakeEncoder, "vmc-out", 39539, "unity"},
    {"dds", "DDS: a Pose sample per frame on a keyed topic (protocol/pose.idl, docs/server.md)", false, &dds::MakeEncoder, "", 0, "",
     &dds::OpenPublisher},
};

}  // namespace

std::span<const OutputFormat> OutputFormats() { return kOutputFormats; }

const OutputFormat& DefaultOutputFormat() { return kOutputFormats[0]; }

std::string OutputFormatNames() {
  std::string names;
  for (const OutputFormat& f : kOutputFormats) names += (names.empty() ? "" : ", ") + std::string(f.name);
  return names;
}

Result<const OutputFormat*> FindOutputFormat(std::string_view name) {
  for (const OutputFormat& f : kOutputFormats) {
    if (f.name == name) return &f;
  }
  return MakeError("unknown output format '" + std::string(name) + "' (" + OutputFormatNames() + ")");
}

}  // namespace animera
