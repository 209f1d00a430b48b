// SPDX-License-Identifier: MIT
//
// BVH out: a skeleton and its motion written as a file other readers take (io/bvh.h says what is written).
#include <array>
#include <charconv>
#include <cmath>
#include <string>

#include "base/text_reader.h"
#include "io/bvh.h"
#include "io/bvh_channels.h"
#include "math/euler.h"

namespace animera {

namespace {

// Shortest text that reads back as exactly this float, in fixed notation: BVH readers differ on
// exponents, none on plain decimals.
void AppendFloat(std::string& out, float value) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::fixed);
  out.append(buffer, result.ptr);
}

// Degrees to 6 decimals, as CMU's files have them: 1e-6 degrees is far below 1e-5 radians.
void AppendDegrees(std::string& out, double degrees) {
  char buffer[400];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, degrees, std::chars_format::fixed, 6);
  out.append(buffer, result.ptr);
}

void AppendVec3(std::string& out, const Vec3& v) {
  for (int i = 0; i < 3; ++i) {
    out += ' ';
    AppendFloat(out, v[i]);
  }
}

// The joint whose position channels carry Motion::root_positions.
size_t TranslatedJoint(const Skeleton& skeleton, const Motion& motion) {
  return motion.translated_joint < skeleton.size() ? motion.translated_joint : 0;
}

std::vector<BvhJointChannels> DefaultChannels(const Skeleton& skeleton, size_t translated) {
  using enum Channel;
  std::vector<BvhJointChannels> channels(skeleton.size(), BvhJointChannels{{kZrotation, kXrotation, kYrotation}});
  for (size_t j = 0; j < skeleton.size(); ++j) {
    if (skeleton[j].parent == kNoParent || j == translated) {
      channels[j].channels = {kXposition, kYposition, kZposition, kZrotation, kXrotation, kYrotation};
    }
  }
  return channels;
}

}  // namespace

std::string FormatBvh(const Skeleton& skeleton, const Motion& motion,
                      const std::vector<BvhJointChannels>* channels) {
  const size_t translated = TranslatedJoint(skeleton, motion);
  const std::vector<BvhJointChannels> layout = channels != nullptr && channels->size() == skeleton.size()
                                                   ? *channels
                                                   : DefaultChannels(skeleton, translated);
  std::vector<std::vector<size_t>> children(skeleton.size());
  std::vector<size_t> roots;
  for (size_t j = 0; j < skeleton.size(); ++j) {
    const int parent = skeleton[j].parent;
    (parent == kNoParent ? roots : children[parent]).push_back(j);
  }

  std::string out = "HIERARCHY\n";
  // Depth first, children in skeleton order, without recursion so any depth is safe. A reader numbers
  // joints in this order, which is the skeleton's own order whenever that is depth first.
  std::vector<size_t> order;
  struct Visit {
    size_t joint;
    size_t next_child;
  };
  std::vector<Visit> stack;
  for (size_t root : roots) {
    stack.push_back({root, 0});
    order.push_back(root);
    out.append("ROOT ").append(skeleton[root].name).append("\n{\n");
    while (!stack.empty()) {
      Visit& visit = stack.back();
      const Joint& joint = skeleton[visit.joint];
      const size_t depth = stack.size();
      auto line = [&](size_t tabs, std::string_view text) { out.append(tabs, '\t').append(text); };
      if (visit.next_child == 0) {
        line(depth, "OFFSET");
        AppendVec3(out, joint.offset);
        const std::vector<Channel>& list = layout[visit.joint].channels;
        out += '\n';
        line(depth, "CHANNELS ");
        out += std::to_string(list.size());
        for (Channel c : list) out.append(1, ' ').append(kChannelNames[static_cast<int>(c)]);
        out += '\n';
      }
      if (visit.next_child < children[visit.joint].size()) {
        const size_t child = children[visit.joint][visit.next_child++];
        line(depth, "JOINT ");
        out.append(skeleton[child].name).append("\n");
        line(depth, "{\n");
        order.push_back(child);
        stack.push_back({child, 0});
        continue;
      }
      if (joint.end_site) {
        line(depth, "End Site\n");
        line(depth, "{\n");
        line(depth + 1, "OFFSET");
        AppendVec3(out, *joint.end_site);
        out += '\n';
        line(depth, "}\n");
      }
      stack.pop_back();
      out.append(stack.size(), '\t').append("}\n");
    }
  }

  const size_t frames = motion.frame_count();
  out += "MOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: ";
  {
    char buffer[400];
    const auto result =
        std::to_chars(buffer, buffer + sizeof buffer, motion.frame_time, std::chars_format::fixed);
    out.append(buffer, result.ptr);
  }
  out += "\n";
  for (size_t f = 0; f < frames; ++f) {
    bool first = true;
    auto separate = [&] {
      if (!first) out += ' ';
      first = false;
    };
    for (size_t j : order) {
      const bool has_rotation = j < motion.joint_count && (f + 1) * motion.joint_count <= motion.rotations.size();
      const Quat rotation = has_rotation ? motion.rotations[f * motion.joint_count + j] : kIdentityQuat;
      const std::vector<Channel>& list = layout[j].channels;
      const ChannelLayout euler = MakeLayout(list, 0);
      const std::array<double, 3> radians = EulerFromQuat(euler.order, ToGlmD(rotation));
      const Vec3 position = j == translated ? motion.root_positions[f] : skeleton[j].offset;
      int rotation_index = 0;
      for (Channel c : list) {
        separate();
        if (IsRotation(c)) {
          AppendDegrees(out, radians[rotation_index++] / kDegreesToRadians);
        } else {
          AppendFloat(out, position[AxisOf(c)]);
        }
      }
    }
    out += "\n";
  }
  return out;
}

Status SaveBvh(const std::string& path, const Skeleton& skeleton, const Motion& motion,
               const std::vector<BvhJointChannels>* channels) {
  if (skeleton.empty()) return MakeError(path + ": cannot write a BVH file for an empty skeleton");
  if (motion.joint_count != skeleton.size() ||
      motion.rotations.size() != motion.frame_count() * motion.joint_count) {
    return MakeError(path + ": the motion has " + std::to_string(motion.joint_count) + " joints and " +
                     std::to_string(motion.rotations.size()) + " rotations for " +
                     std::to_string(motion.frame_count()) + " frames; the skeleton has " +
                     std::to_string(skeleton.size()) + " joints");
  }
  if (channels != nullptr && channels->size() != skeleton.size()) {
    return MakeError(path + ": " + std::to_string(channels->size()) + " channel lists for " +
                     std::to_string(skeleton.size()) + " joints");
  }
  return WriteFile(path, FormatBvh(skeleton, motion, channels));
}

}  // namespace animera
