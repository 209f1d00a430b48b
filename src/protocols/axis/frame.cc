// SPDX-License-Identifier: MIT
#include "protocols/axis/frame.h"

namespace animera::axis {

std::string_view FormName(Form form) {
  switch (form) {
    case Form::kBinarySdk:
      return "binary (sdk header)";
    case Form::kBinaryV11:
      return "binary (v11 header)";
    case Form::kText:
      break;
  }
  return "text";
}

}  // namespace animera::axis
