// SPDX-License-Identifier: MIT
#include "protocols/egress.h"

#include "protocols/native/frame_encoder.h"
#include "protocols/vmc/encoder.h"

namespace animera {

std::string_view OutputFormatName(OutputFormat format) {
  switch (format) {
    case OutputFormat::kNative: return "native";
    case OutputFormat::kVmc: return "vmc";
  }
  return "?";
}

Result<OutputFormat> ParseOutputFormat(std::string_view name) {
  for (OutputFormat f : kOutputFormats) {
    if (OutputFormatName(f) == name) return f;
  }
  return MakeError("unknown output format '" + std::string(name) + "' (native, vmc)");
}

Result<std::unique_ptr<EgressEncoder>> MakeEncoder(OutputFormat format, const EncoderSetup& setup) {
  switch (format) {
    case OutputFormat::kNative: return native::MakeFrameEncoder(setup);
    case OutputFormat::kVmc: return vmc::MakeEncoder(setup);
  }
  return MakeError("unknown output format");
}

}  // namespace animera
