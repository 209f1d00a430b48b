// SPDX-License-Identifier: MIT
#include "protocols/native/output_description.h"

#include "protocols/datagram.h"
#include "protocols/native/messages.h"

namespace animera::native {

std::vector<uint8_t> BuildOutputDescription(std::string_view stream, const Skeleton& target, uint32_t retarget_generation,
                                            int32_t root_joint) {
  flatbuffers::FlatBufferBuilder b(1024);
  const auto name = b.CreateString(stream);
  const auto character = b.CreateString(target.name());
  const auto skeleton = WriteSkeleton(b, target);
  b.Finish(fb::CreateOutputDescription(b, name, character, retarget_generation, skeleton, root_joint),
           fb::OutputDescriptionIdentifier());
  // The shell may append a shared key's tag: that must fit too.
  if (b.GetSize() + 64 > kMaxDatagram) return {};
  return std::vector<uint8_t>(b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize());
}

Result<OutputDescriptionInfo> ReadOutputDescription(const fb::OutputDescription& d, const std::string& where) {
  if (d.target() == nullptr) return MakeError(where + ": an output description without its character");
  Result<Skeleton> target = ReadSkeleton(*d.target(), where);
  if (!target) return target.error();
  OutputDescriptionInfo info;
  info.stream = d.stream() != nullptr ? d.stream()->str() : std::string();
  info.character = d.character() != nullptr ? d.character()->str() : std::string();
  info.retarget_generation = d.retarget_generation();
  info.target = std::move(*target);
  info.root_joint = d.root_joint();
  return info;
}

}  // namespace animera::native
