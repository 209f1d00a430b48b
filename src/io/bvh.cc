// SPDX-License-Identifier: MIT
#include "io/bvh.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <new>
#include <optional>
#include <stdexcept>
#include <unordered_map>

#include "base/text_reader.h"
#include "io/bvh_channels.h"

namespace animera {
namespace {

std::optional<Channel> ParseChannel(std::string_view name) {
  for (size_t i = 0; i < kChannelNames.size(); ++i) {
    if (kChannelNames[i] == name) return static_cast<Channel>(i);
  }
  return std::nullopt;
}

std::string JoinTokens(const std::vector<std::string_view>& tokens, size_t first, std::string_view glue) {
  std::string joined;
  for (size_t i = first; i < tokens.size(); ++i) {
    if (i > first) joined += glue;
    joined += tokens[i];
  }
  return joined;
}

// "where:N: " for the line the text ended on; an empty text is reported at line 1, where a person
// would look.
std::string AtEnd(const TextReader& reader) {
  return reader.where() + ":" + std::to_string(std::max<size_t>(reader.line_number(), 1)) + ": ";
}

// A block of the hierarchy being read: a joint (ROOT/JOINT) or an End Site.
struct OpenBlock {
  int joint = -1;  // index into joints; for an End Site, the joint that owns it
  bool end_site = false;
  bool opened = false;  // its '{' has been read
  bool has_offset = false;
  bool has_channels = false;
  size_t line = 0;
  Vec3 offset{0.0f};
};

struct PendingJoint {
  std::string name;
  int parent = kNoParent;
  Vec3 offset{0.0f};
  std::optional<Vec3> end_site;
  size_t end_site_line = 0;
  std::vector<Channel> channels;
  size_t line = 0;           // where it was declared
  size_t channels_line = 0;  // where its CHANNELS were
};

struct Hierarchy {
  std::vector<PendingJoint> joints;
  bool saw_motion = false;  // the reader stands on the MOTION line
};

std::string JointPrefix(const PendingJoint& joint) { return "joint " + QuotedName(joint.name) + ": "; }

// Reads HIERARCHY up to and including the MOTION line (or the end of the text, which leaves
// saw_motion false).
Result<Hierarchy> ReadHierarchy(TextReader& reader) {
  if (!reader.NextLine()) return MakeError(AtEnd(reader) + "empty file; a BVH file starts with HIERARCHY");
  if (reader.tokens()[0] != "HIERARCHY" || reader.tokens().size() != 1) {
    return reader.Fail("expected HIERARCHY, found " + Quoted(reader.line()) + "; this is not a BVH file");
  }
  Hierarchy hierarchy;
  std::vector<PendingJoint>& joints = hierarchy.joints;
  std::vector<OpenBlock> stack;
  std::unordered_map<std::string, size_t> names;  // joint name -> line it was declared on
  bool root_closed = false;
  size_t root_line = 0;

  auto describe_open = [&](const OpenBlock& block) {
    const std::string& name = joints[block.joint].name;
    return (block.end_site ? "the End Site of joint " + QuotedName(name) : "joint " + QuotedName(name)) +
           " (opened on line " + std::to_string(block.line) + ")";
  };
  // An error inside a block names its joint.
  auto fail_in = [&](const std::string& message) {
    if (stack.empty()) return reader.Fail(message);
    return reader.Fail(JointPrefix(joints[stack.back().joint]) + message);
  };

  while (reader.NextLine()) {
    std::vector<std::string_view> t = reader.tokens();  // a copy: hierarchy lines are few and short
    const std::string_view keyword = t[0];
    // "ROOT Hips {" is read as if the brace stood on the next line.
    const bool opens_here =
        (keyword == "ROOT" || keyword == "JOINT" || keyword == "End") && t.size() > 1 && t.back() == "{";
    if (opens_here) t.pop_back();
    if (!stack.empty() && !stack.back().opened) {
      if (keyword != "{" || t.size() != 1) {
        return fail_in("expected '{' on its own line after " + describe_open(stack.back()) + ", found " +
                       Quoted(reader.line()));
      }
      stack.back().opened = true;
      continue;
    }
    if (keyword == "ROOT" || keyword == "JOINT") {
      if (keyword == "ROOT" && !joints.empty()) {
        return reader.Fail("a second ROOT (the first, " + QuotedName(joints[0].name) + ", is on line " +
                           std::to_string(root_line) + "); a BVH file holds exactly one skeleton");
      }
      if (keyword == "JOINT") {
        if (stack.empty()) {
          return reader.Fail(root_closed ? "JOINT after the root joint has closed; expected MOTION"
                                         : "JOINT before ROOT");
        }
        if (stack.back().end_site) return fail_in("JOINT inside an End Site");
      }
      if (t.size() < 2) return reader.Fail(std::string(keyword) + " needs a joint name");
      PendingJoint joint;
      // Some exporters (3ds Max Biped) write names with spaces; they are kept, single-spaced.
      joint.name = JoinTokens(t, 1, " ");
      joint.parent = stack.empty() ? kNoParent : stack.back().joint;
      joint.line = reader.line_number();
      if (const auto [it, added] = names.emplace(joint.name, joint.line); !added) {
        return reader.Fail(JointPrefix(joint) + "name is used by more than one joint (first on line " +
                           std::to_string(it->second) + ")");
      }
      if (keyword == "ROOT") root_line = joint.line;
      joints.push_back(std::move(joint));
      OpenBlock block;
      block.joint = static_cast<int>(joints.size() - 1);
      block.line = reader.line_number();
      block.opened = opens_here;
      stack.push_back(block);
    } else if (keyword == "End") {
      if (t.size() != 2 || (t[1] != "Site" && t[1] != "site")) {
        return fail_in("expected 'End Site', found " + Quoted(reader.line()));
      }
      if (stack.empty()) return reader.Fail("End Site outside any joint");
      if (stack.back().end_site) return fail_in("End Site inside an End Site");
      const PendingJoint& owner = joints[stack.back().joint];
      if (owner.end_site_line != 0) {
        return fail_in("a second End Site (the first is on line " + std::to_string(owner.end_site_line) +
                       "); a joint has at most one");
      }
      joints[stack.back().joint].end_site_line = reader.line_number();
      OpenBlock block;
      block.joint = stack.back().joint;
      block.end_site = true;
      block.line = reader.line_number();
      block.opened = opens_here;
      stack.push_back(block);
    } else if (keyword == "OFFSET") {
      if (stack.empty()) return reader.Fail("OFFSET outside any joint");
      OpenBlock& block = stack.back();
      if (block.has_offset) return fail_in("a second OFFSET");
      if (t.size() != 4) return fail_in("OFFSET needs 3 numbers, found " + std::to_string(t.size() - 1));
      for (int i = 0; i < 3; ++i) {
        if (!ParseFloat(t[i + 1], block.offset[i])) {
          return fail_in("OFFSET value " + Quoted(t[i + 1]) + " is not a finite number");
        }
        if (std::abs(block.offset[i]) > kMaxCoordinate) {
          return fail_in("OFFSET value " + Quoted(t[i + 1]) + " is more than " + std::to_string(static_cast<long>(kMaxCoordinate)) +
                         " units from the parent");
        }
      }
      block.has_offset = true;
    } else if (keyword == "CHANNELS") {
      if (stack.empty()) return reader.Fail("CHANNELS outside any joint");
      OpenBlock& block = stack.back();
      if (block.end_site) return fail_in("CHANNELS inside an End Site; an End Site has none");
      if (block.has_channels) return fail_in("a second CHANNELS");
      long long count = 0;
      if (t.size() < 2 || !ParseInt(t[1], count) || count < 0 || count > 6) {
        return fail_in("CHANNELS needs a count from 0 to 6, found " +
                       (t.size() < 2 ? std::string("nothing") : Quoted(t[1])));
      }
      const size_t listed = t.size() - 2;
      if (listed != static_cast<size_t>(count)) {
        return fail_in("CHANNELS says " + std::to_string(count) + " but lists " + std::to_string(listed));
      }
      PendingJoint& joint = joints[block.joint];
      for (size_t i = 2; i < t.size(); ++i) {
        const std::optional<Channel> channel = ParseChannel(t[i]);
        if (!channel) {
          return fail_in("unknown channel " + Quoted(t[i]) +
                         " (channels are Xposition Yposition Zposition Xrotation Yrotation Zrotation)");
        }
        if (std::find(joint.channels.begin(), joint.channels.end(), *channel) != joint.channels.end()) {
          return fail_in("channel " + Quoted(t[i]) + " is listed twice");
        }
        joint.channels.push_back(*channel);
      }
      joint.channels_line = reader.line_number();
      block.has_channels = true;
    } else if (keyword == "{") {
      return stack.empty() ? reader.Fail("'{' without a ROOT, JOINT or End Site before it")
                           : fail_in("a second '{'");
    } else if (keyword == "}") {
      if (t.size() != 1) return fail_in("expected '}' on its own line, found " + Quoted(reader.line()));
      if (stack.empty()) return reader.Fail("'}' without an open joint");
      const OpenBlock block = stack.back();
      if (!block.has_offset) return fail_in("no OFFSET in " + describe_open(block));
      PendingJoint& joint = joints[block.joint];
      if (block.end_site) {
        joint.end_site = block.offset;
      } else {
        // A joint without CHANNELS is read as having none: the file is unambiguous about it.
        joint.offset = block.offset;
      }
      stack.pop_back();
      if (stack.empty()) root_closed = true;
    } else if (keyword == "MOTION") {
      if (!stack.empty()) return reader.Fail("MOTION before " + describe_open(stack.back()) + " is closed");
      if (joints.empty()) return reader.Fail("MOTION before any ROOT");
      if (t.size() != 1) return reader.Fail("expected MOTION on its own line, found " + Quoted(reader.line()));
      hierarchy.saw_motion = true;
      return hierarchy;
    } else {
      return fail_in("unexpected " + Quoted(keyword) + " in the HIERARCHY section");
    }
  }
  if (!stack.empty()) return MakeError(AtEnd(reader) + "the file ends inside " + describe_open(stack.back()));
  if (joints.empty()) return MakeError(AtEnd(reader) + "the file ends before any ROOT");
  return hierarchy;
}

Result<Skeleton> BuildSkeleton(const Hierarchy& hierarchy, const std::string& where) {
  SkeletonBuilder builder;
  builder.SetAxes(kBvhAxes);
  for (const PendingJoint& p : hierarchy.joints) {
    builder.Add(Joint{p.name, p.parent, p.offset, kIdentityQuat, p.end_site});
  }
  return builder.Build(where);
}

// Reads "Frames: N" or "Frame Time: T" (label given without spaces), however it is spaced
// ("Frames:3069", "Frames :  3069"). The value is one token: "Frames: 10 20" is not 1020.
std::optional<std::string> HeaderValue(const TextReader& reader, std::string_view label) {
  const std::vector<std::string_view>& t = reader.tokens();
  std::string joined;
  size_t i = 0;
  while (i < t.size() && joined.size() < label.size()) joined += t[i++];
  if (joined.size() < label.size() || joined.compare(0, label.size(), label) != 0) return std::nullopt;
  std::string value = joined.substr(label.size());
  if (value.empty()) {
    if (i + 1 != t.size()) return std::nullopt;
    value = std::string(t[i]);
  } else if (i != t.size()) {
    return std::nullopt;
  }
  return value;
}

// One past the largest frame count worth reserving memory for: every value needs at least two
// bytes ("0 "), so a header claiming more frames than the text can hold does not allocate for them.
size_t PlausibleFrames(long long header, size_t text_size, size_t values_per_frame) {
  const size_t most = text_size / (2 * std::max<size_t>(values_per_frame, 1)) + 1;
  return std::min(static_cast<size_t>(header), most);
}

Result<BvhFile> ParseBvhText(std::string_view text, const std::string& where) {
  TextReader reader(text, where, '\0');
  Result<Hierarchy> read = ReadHierarchy(reader);
  if (!read) return read.error();
  const Hierarchy& hierarchy = *read;
  if (!hierarchy.saw_motion) {
    return MakeError(AtEnd(reader) + "the file ends after the hierarchy; expected MOTION");
  }
  Result<Skeleton> skeleton = BuildSkeleton(hierarchy, where);
  if (!skeleton) return skeleton.error();

  BvhFile file;
  file.skeleton = std::move(*skeleton);
  const size_t joint_count = hierarchy.joints.size();
  std::vector<ChannelLayout> layouts;
  // For each value of a frame line, the joint and channel it belongs to (for messages).
  std::vector<std::pair<int, Channel>> value_owner;
  for (size_t j = 0; j < joint_count; ++j) {
    const PendingJoint& p = hierarchy.joints[j];
    file.channels.push_back(BvhJointChannels{p.channels});
    layouts.push_back(MakeLayout(p.channels, static_cast<int>(value_owner.size())));
    for (Channel c : p.channels) value_owner.emplace_back(static_cast<int>(j), c);
    const bool positions = std::any_of(p.channels.begin(), p.channels.end(),
                                       [](Channel c) { return !IsRotation(c); });
    if (positions && p.parent != kNoParent) {
      file.warnings.push_back(where + ":" + std::to_string(p.channels_line) + ": " + JointPrefix(p) +
                              "position channels on a non-root joint are read but dropped; only the "
                              "root's translation is kept, other joints use their OFFSET");
    }
  }
  const size_t values_per_frame = value_owner.size();

  if (!reader.NextLine()) return MakeError(AtEnd(reader) + "the file ends after MOTION; expected 'Frames: N'");
  const size_t frames_line = reader.line_number();
  long long header_frames = 0;
  const std::optional<std::string> frames_text = HeaderValue(reader, "Frames:");
  if (!frames_text) return reader.Fail("expected 'Frames: N' after MOTION, found " + Quoted(reader.line()));
  if (!ParseInt(*frames_text, header_frames) || header_frames < 0) {
    return reader.Fail("the frame count " + Quoted(*frames_text) + " is not a whole number of 0 or more");
  }
  if (!reader.NextLine()) return MakeError(AtEnd(reader) + "the file ends after Frames; expected 'Frame Time: T'");
  const std::optional<std::string> time_text = HeaderValue(reader, "FrameTime:");
  if (!time_text) return reader.Fail("expected 'Frame Time: T' after Frames, found " + Quoted(reader.line()));
  double frame_time = 0;
  if (!ParseDouble(*time_text, frame_time) || !(frame_time > 0)) {
    return reader.Fail("the frame time " + Quoted(*time_text) + " is not a positive number of seconds");
  }

  Motion& motion = file.motion;
  motion.frame_time = frame_time;
  motion.joint_count = joint_count;
  if (values_per_frame == 0) {
    // Without channels every frame line would be empty, and empty lines cannot be counted.
    if (header_frames > 0) {
      return MakeError(where + ":" + std::to_string(frames_line) + ": Frames says " +
                       std::to_string(header_frames) + " but no joint has channels, so there is no frame "
                       "data to read");
    }
    if (reader.NextLine()) return reader.Fail("unexpected " + Quoted(reader.line()) + " after the frame data");
    return file;
  }

  // Joints without channels cost no frame text, so the rotations reserved are capped by the text
  // size as well; growth past the reserve is still possible and still checked for memory.
  const size_t reserve = PlausibleFrames(header_frames, text.size(), values_per_frame);
  motion.rotations.reserve(std::min(reserve, text.size() / joint_count + 1) * joint_count);
  motion.root_positions.reserve(reserve);
  std::vector<double> values(values_per_frame);
  const Joint& root = file.skeleton[0];
  while (reader.NextLine()) {
    const size_t frame = motion.frame_count();
    const std::vector<std::string_view>& t = reader.tokens();
    if (t.size() != values_per_frame) {
      return reader.Fail("frame " + std::to_string(frame) + " has " + std::to_string(t.size()) +
                         " values, expected " + std::to_string(values_per_frame));
    }
    for (size_t v = 0; v < values_per_frame; ++v) {
      // Positions end up as floats, so they must be finite as floats, not just as doubles.
      bool good = false;
      if (IsRotation(value_owner[v].second)) {
        good = ParseDouble(t[v], values[v]);
      } else {
        float position = 0;
        good = ParseFloat(t[v], position);
        values[v] = position;
      }
      if (!good) {
        const auto& [joint, channel] = value_owner[v];
        return reader.Fail("frame " + std::to_string(frame) + ": value " + std::to_string(v + 1) + " " +
                           Quoted(t[v]) + " (joint " + QuotedName(hierarchy.joints[joint].name) + " " +
                           std::string(kChannelNames[static_cast<int>(channel)]) +
                           ") is not a finite number");
      }
    }
    for (size_t j = 0; j < joint_count; ++j) {
      const ChannelLayout& layout = layouts[j];
      std::array<double, 3> radians{};
      for (int i = 0; i < 3; ++i) {
        if (layout.rotation_value[i] >= 0) radians[i] = values[layout.rotation_value[i]] * kDegreesToRadians;
      }
      motion.rotations.push_back(FromGlm(QuatFromEuler(layout.order, radians)));
    }
    Vec3 position = root.offset;
    for (int axis = 0; axis < 3; ++axis) {
      const int v = layouts[0].position_value[axis];
      if (v >= 0) position[axis] = static_cast<float>(values[v]);
    }
    motion.root_positions.push_back(position);
  }

  const size_t frames = motion.frame_count();
  if (frames < static_cast<size_t>(header_frames)) {
    return MakeError(AtEnd(reader) + "the file ends after " + std::to_string(frames) +
                     " frame lines, but Frames on line " + std::to_string(frames_line) + " says " +
                     std::to_string(header_frames));
  }
  if (frames > static_cast<size_t>(header_frames)) {
    file.warnings.push_back(where + ":" + std::to_string(frames_line) + ": " + std::to_string(frames) +
                            " frame lines, header says " + std::to_string(header_frames) + "; reading all " +
                            std::to_string(frames));
  }
  return file;
}

}  // namespace

Result<BvhFile> ParseBvh(std::string_view text, const std::string& where) {
  // A valid file can still ask for more memory than there is (many joints without channels times
  // many frames); that is reported like any other bad input rather than ending the program.
  try {
    return ParseBvhText(text, where);
  } catch (const std::bad_alloc&) {
    return MakeError(where + ": out of memory reading the file");
  } catch (const std::length_error&) {
    return MakeError(where + ": out of memory reading the file");
  }
}

Result<BvhFile> LoadBvh(const std::string& path) {
  Result<std::string> text = ReadFile(path);
  if (!text) return text.error();
  return ParseBvh(*text, path);
}

Result<BvhFile> ParseBvhSkeleton(std::string_view text, const std::string& where) {
  TextReader reader(text, where, '\0');
  Result<Hierarchy> read = ReadHierarchy(reader);
  if (!read) return read.error();
  Result<Skeleton> skeleton = BuildSkeleton(*read, where);
  if (!skeleton) return skeleton.error();
  BvhFile file;
  file.skeleton = std::move(*skeleton);
  for (const PendingJoint& p : read->joints) file.channels.push_back(BvhJointChannels{p.channels});
  file.motion.joint_count = file.skeleton.size();
  return file;
}

}  // namespace animera
