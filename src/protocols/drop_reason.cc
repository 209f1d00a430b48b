// SPDX-License-Identifier: MIT
#include "protocols/drop_reason.h"

namespace animera {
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
    {"building", "a frame that came while a retarget of its stream was still building"},
    {"skeleton", "a skeleton that does not validate"},
    {"subscription", "a subscription that cannot be served"},
    {"limit", "a subscription over the limits"},
    {"unsubscribed", "a heartbeat or unsubscribe for no subscription"},
    {"send", "an outgoing frame the socket refused"},
    {"range", "a frame with a root position more than a million units out"},
    {"osc", "a datagram that is neither an OSC message nor a bundle"},
    {"osc_truncated", "an OSC datagram cut short inside a string, argument or bundle element"},
    {"osc_padding", "an OSC datagram with non-zero padding"},
    {"osc_tags", "an OSC message with missing or unknown type tags"},
    {"osc_size", "an OSC bundle whose element size lies"},
    {"osc_trailing", "an OSC message with bytes after its last argument"},
    {"osc_depth", "OSC bundles nested too deep"},
    {"osc_count", "an OSC datagram with too many messages"},
    {"vmc_address", "a VMC message with an unknown address (ignored)"},
    {"vmc_args", "a VMC message with too few arguments or wrong types (ignored)"},
    {"vmc_extra", "a VMC message with more arguments than it takes (extra ones ignored, message used)"},
    {"vmc_bone", "a VMC bone the stream's skeleton does not have"},
    {"vmc_senders", "a VMC sender over the listener's limit of senders"},
    {"mocopi", "a datagram that is not a mocopi packet"},
    {"mocopi_truncated", "a mocopi packet with a field running past its end"},
    {"mocopi_version", "a mocopi packet of a version other than 1"},
    {"mocopi_bones", "a mocopi definition or frame with missing, repeated or unknown bones"},
    {"xsens", "a datagram that is not an Xsens MVN datagram"},
    {"xsens_truncated", "an Xsens datagram whose size disagrees with its header, items or strings"},
    {"xsens_type", "an Xsens datagram of a type not used (or a character's second pose type)"},
    {"xsens_segments", "an Xsens pose with missing, repeated or unknown segments, or counts other than MVN's"},
    {"xsens_incomplete", "an Xsens sample split over datagrams that did not all arrive in order"},
    {"xsens_timecode", "an Xsens time code that is not HH:MM:SS.mmm"},
    {"xsens_character", "an Xsens character the listener does not follow"},
    {"axis", "a datagram that is not an Axis Neuron BVH frame, binary or text"},
    {"axis_header", "an Axis binary frame whose header is cut short, lacks its tokens, or has flags that disagree with its count"},
    {"axis_version", "an Axis binary frame of a data version other than 1.x"},
    {"axis_length", "an Axis frame longer than its header says, or than the 16 KiB a split frame may take"},
    {"axis_incomplete", "an Axis frame split over datagrams whose rest never came"},
    {"axis_text", "an Axis text frame with a missing or malformed avatar index, name or value"},
    {"rokoko", "a datagram that is neither an LZ4 frame nor JSON"},
    {"rokoko_lz4", "a Rokoko LZ4 frame that does not decompress, or decompresses to more than 1 MiB"},
    {"rokoko_json", "a Rokoko datagram whose JSON does not parse"},
    {"rokoko_version", "a Rokoko frame of a JSON version other than 3 (choose JSON v3 in Studio)"},
    {"rokoko_layout", "a Rokoko frame with a field missing or of the wrong type"},
    {"rokoko_no_body", "a Rokoko actor with neither suit nor gloves (no pose)"},
    {"rokoko_face", "a Rokoko actor's face data (ignored)"},
    {"rokoko_prop", "a Rokoko prop (ignored)"},
    {"senders", "a sender or actor over the listener's limit"},
    {"natnet", "a datagram that is not a NatNet message"},
    {"natnet_ignored", "a NatNet message we do not use (requests, responses, strings, frames without skeletons or rigid bodies)"},
    {"natnet_truncated", "a NatNet message shorter than its payload size"},
    {"natnet_layout", "a NatNet message that does not parse with its version's layout"},
    {"natnet_version", "a NatNet server of a version we do not decode"},
    {"natnet_bones", "a NatNet skeleton frame with unknown or repeated bones"},
    {"natnet_untracked", "a NatNet skeleton or rigid body not tracked in the frame"},
    {"not_allowed", "a datagram from an address outside the port's allowlist"},
    {"foreign", "a frame or announcement for a live stream another sender owns"},
    {"streams", "an announcement for a new stream over max_streams"},
    {"stream_name", "an empty stream name or one longer than 256 bytes"},
    {"unproven", "a request without a valid address token, answered with a Challenge (each client's first is one)"},
    {"unauthenticated", "a datagram without a good tag of the shared key"},
    {"replayed", "a keyed datagram whose nonce was taken already, or far behind its sender's newest"},
    {"untimely", "a keyed datagram sent before the server started or more than key_freshness_ms from its clock"},
    {"undescribed", "a multicast frame of a retarget generation its group's description has not named yet"},
};
static_assert(std::size(kTexts) == static_cast<size_t>(DropReason::kCount));

}  // namespace

std::string_view DropReasonName(DropReason reason) { return kTexts[static_cast<size_t>(reason)].name; }
std::string_view DropReasonDescription(DropReason reason) {
  return kTexts[static_cast<size_t>(reason)].description;
}
std::string_view DropReasonDescription(std::string_view name) {
  for (const auto& text : kTexts) {
    if (text.name == name) return text.description;
  }
  return {};
}

}  // namespace animera
