// SPDX-License-Identifier: MIT
//
// The output formats the server can send, one registry row per format (protocols/egress.h says what a
// row is). Destinations name a row (`format vmc`); subscriptions get the format of the listener they
// subscribed on. To add a format: an encoder in its protocol's folder and one row in output_formats.cc.
#pragma once

#include <span>
#include <string>
#include <string_view>

#include "base/result.h"
#include "protocols/egress.h"

namespace animera {

// Every row, in the order help lists them; the first is the default for destinations.
std::span<const OutputFormat> OutputFormats();
const OutputFormat& DefaultOutputFormat();
// The row named `name`; the error lists the names there are.
Result<const OutputFormat*> FindOutputFormat(std::string_view name);
// "native, vmc": the names, for help and errors.
std::string OutputFormatNames();

}  // namespace animera
