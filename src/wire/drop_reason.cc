// SPDX-License-Identifier: MIT
#include "wire/drop_reason.h"

namespace animera::wire {
namespace {

struct Text {
  std::string_view name, description;
};

constexpr Text kTexts[] = {
    {"none", "not dropped"},
    {"empty", "an empty datagram"},
    {"short", "a datagram too short to hold a message"},
    {"oversize", "a datagram larger than the receive buffer"},
    {"identifier", "a datagram that is not an AnimeraMera message"},
    {"port", "a message sent to the wrong port"},
    {"malformed", "a message the FlatBuffers verifier rejected"},
    {"stream", "a frame for a stream with no known skeleton"},
    {"joints", "a frame whose rotation count does not match its skeleton"},
    {"nan", "a frame with a NaN or infinite value"},
    {"norm", "a frame with a rotation too far from unit length"},
    {"stale", "a frame older than its stream's newest"},
    {"duplicate", "a frame repeating a sequence number"},
    {"superseded", "a frame replaced by a newer one in the same receive batch"},
    {"skeleton", "a skeleton that does not validate"},
    {"subscription", "a subscription that cannot be served"},
    {"limit", "a subscription over the limits"},
    {"unsubscribed", "a heartbeat or unsubscribe for no subscription"},
    {"send", "an outgoing frame the socket refused"},
};
static_assert(std::size(kTexts) == static_cast<size_t>(DropReason::kCount));

}  // namespace

std::string_view DropReasonName(DropReason reason) { return kTexts[static_cast<size_t>(reason)].name; }
std::string_view DropReasonDescription(DropReason reason) {
  return kTexts[static_cast<size_t>(reason)].description;
}

}  // namespace animera::wire
