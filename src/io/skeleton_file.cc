// SPDX-License-Identifier: MIT
#include "io/skeleton_file.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <optional>
#include <unordered_map>

#include "io/bvh.h"
#include "base/text_reader.h"

namespace animera {
namespace {

constexpr std::string_view kMagic = "animera-skeleton";
constexpr long long kVersion = 1;
constexpr std::array<std::string_view, 5> kKeys = {"offset", "orient", "rotation", "end", "channels"};

bool IsKey(std::string_view token) {
  for (std::string_view key : kKeys) {
    if (key == token) return true;
  }
  return false;
}

std::string JoinTokens(const std::vector<std::string_view>& tokens, size_t first) {
  std::string joined;
  for (size_t i = first; i < tokens.size(); ++i) {
    if (i > first) joined += ' ';
    joined += tokens[i];
  }
  return joined;
}

struct JointLine {
  std::string name;
  std::string parent;  // empty for the root
  std::optional<Vec3> offset;
  std::optional<std::array<double, 3>> orient;
  std::optional<std::array<double, 4>> rotation;
  std::optional<Vec3> end;
  std::optional<EulerOrder> channels;
};

// Reads `count` numbers after tokens[i] (the key) into `values`; advances i past them.
template <class T, size_t N>
std::optional<Error> ReadNumbers(const TextReader& reader, const std::string& prefix, size_t& i,
                                 std::array<T, N>& values) {
  const std::vector<std::string_view>& t = reader.tokens();
  const std::string_view key = t[i];
  for (size_t k = 0; k < N; ++k) {
    const size_t at = i + 1 + k;
    if (at >= t.size() || IsKey(t[at])) {
      return reader.Fail(prefix + Quoted(key) + " needs " + std::to_string(N) + " numbers, found " +
                         std::to_string(k));
    }
    bool good = false;
    if constexpr (std::is_same_v<T, float>) {
      good = ParseFloat(t[at], values[k]);
    } else {
      good = ParseDouble(t[at], values[k]);
    }
    if (!good) {
      return reader.Fail(prefix + Quoted(key) + " value " + Quoted(t[at]) + " is not a finite number");
    }
  }
  i += 1 + N;
  return std::nullopt;
}

Result<JointLine> ReadJoint(const TextReader& reader) {
  const std::vector<std::string_view>& t = reader.tokens();
  if (t.size() < 3) return reader.Fail("a joint line needs: joint NAME PARENT offset X Y Z ...");
  JointLine joint;
  joint.name = std::string(t[1]);
  if (joint.name == "-" || IsKey(joint.name)) {
    return reader.Fail("joint " + QuotedName(joint.name) + ": this word cannot be a joint name");
  }
  const std::string prefix = "joint " + QuotedName(joint.name) + ": ";
  if (IsKey(t[2])) return reader.Fail(prefix + "the parent comes before " + Quoted(t[2]) + " ('-' for the root)");
  if (t[2] != "-") joint.parent = std::string(t[2]);
  size_t i = 3;
  while (i < t.size()) {
    const std::string_view key = t[i];
    auto duplicate = [&] { return reader.Fail(prefix + Quoted(key) + " is given twice"); };
    if (key == "offset" || key == "end") {
      std::optional<Vec3>& target = key == "offset" ? joint.offset : joint.end;
      if (target) return duplicate();
      std::array<float, 3> v{};
      if (std::optional<Error> error = ReadNumbers(reader, prefix, i, v)) return *error;
      target = Vec3(v[0], v[1], v[2]);
    } else if (key == "orient") {
      if (joint.orient) return duplicate();
      std::array<double, 3> v{};
      if (std::optional<Error> error = ReadNumbers(reader, prefix, i, v)) return *error;
      joint.orient = v;
    } else if (key == "rotation") {
      if (joint.rotation) return duplicate();
      std::array<double, 4> v{};
      if (std::optional<Error> error = ReadNumbers(reader, prefix, i, v)) return *error;
      joint.rotation = v;
    } else if (key == "channels") {
      if (joint.channels) return duplicate();
      if (i + 1 >= t.size() || IsKey(t[i + 1])) return reader.Fail(prefix + "'channels' needs an order, e.g. ZXY");
      joint.channels = ParseEulerOrder(t[i + 1]);
      if (!joint.channels) {
        return reader.Fail(prefix + "channels " + Quoted(t[i + 1]) +
                           " is not an Euler order (three distinct axes, e.g. ZXY)");
      }
      i += 2;
    } else {
      return reader.Fail(prefix + "unknown key " + Quoted(key) + " (keys: offset, orient, rotation, end, channels)");
    }
  }
  if (!joint.offset) return reader.Fail(prefix + "'offset' is required");
  if (joint.orient && joint.rotation) {
    return reader.Fail(prefix + "give 'orient' or 'rotation', not both: they say the same thing");
  }
  return joint;
}

Quat RestRotation(const JointLine& joint) {
  if (joint.orient) {
    // Maya applies jointOrient X first: R = Rz * Ry * Rx.
    const std::array<double, 3>& o = *joint.orient;
    return FromGlm(QuatFromEuler(kEulerZYX, {o[2] * kDegreesToRadians, o[1] * kDegreesToRadians,
                                             o[0] * kDegreesToRadians}));
  }
  if (joint.rotation) {
    const std::array<double, 4>& r = *joint.rotation;
    const glm::dquat q = glm::normalize(glm::dquat(r[3], r[0], r[1], r[2]));
    return FromGlm(q);
  }
  return kIdentityQuat;
}

// Shortest text that reads back as exactly this float.
void AppendFloat(std::string& out, float value) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

// Nine significant digits: enough for any float to read back exactly, and plain to read.
void AppendSignificant9(std::string& out, float value) {
  char buffer[64];
  const auto result =
      std::to_chars(buffer, buffer + sizeof buffer, static_cast<double>(value), std::chars_format::general, 9);
  out.append(buffer, result.ptr);
}

void AppendVec3(std::string& out, std::string_view key, const Vec3& v) {
  out.append(1, ' ').append(key);
  for (int i = 0; i < 3; ++i) {
    out += ' ';
    AppendFloat(out, v[i]);
  }
}

// ToString(AxisConvention) prints an unnamed unit with %g (six digits: inches become 39.3701), which
// would not read back as the same convention; such a unit is written in full here.
std::string AxesText(const AxisConvention& axes) {
  std::string text = ToString(axes);
  const size_t unit = text.rfind(",unit=");
  if (unit == std::string::npos || axes.units_per_meter == 100.0 || axes.units_per_meter == 1.0) return text;
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, axes.units_per_meter);
  text.resize(unit + 6);
  text.append(buffer, result.ptr);
  return text;
}

}  // namespace

Result<SkeletonFile> ParseSkeletonFile(std::string_view text, const std::string& where) {
  TextReader reader(text, where, '#');
  if (!reader.NextLine()) {
    return MakeError(where + ":" + std::to_string(std::max<size_t>(reader.line_number(), 1)) +
                     ": empty file; expected '" + std::string(kMagic) + " 1'");
  }
  if (reader.tokens()[0] != kMagic) {
    return reader.Fail("not an animera skeleton file (the first line must be '" + std::string(kMagic) +
                       " 1')");
  }
  long long version = 0;
  if (reader.tokens().size() != 2 || !ParseInt(reader.tokens()[1], version)) {
    return reader.Fail("expected '" + std::string(kMagic) + " VERSION', found " + Quoted(reader.line()));
  }
  if (version != kVersion) {
    return reader.Fail("unknown version " + std::to_string(version) + "; this build reads version " +
                       std::to_string(kVersion));
  }

  std::string name;
  size_t name_line = 0, axes_line = 0;
  AxisConvention axes = kBvhAxes;
  std::vector<JointLine> joints;
  std::vector<size_t> lines;
  std::unordered_map<std::string, size_t> index;  // joint name -> position in `joints`
  bool have_root = false;
  while (reader.NextLine()) {
    const std::vector<std::string_view>& t = reader.tokens();
    const std::string_view keyword = t[0];
    if (keyword == "name" || keyword == "axes") {
      size_t& seen = keyword == "name" ? name_line : axes_line;
      if (seen != 0) {
        return reader.Fail(Quoted(keyword) + " is given twice (first on line " + std::to_string(seen) + ")");
      }
      if (!joints.empty()) return reader.Fail(Quoted(keyword) + " must come before the first joint");
      if (t.size() < 2) return reader.Fail(Quoted(keyword) + " needs a value");
      seen = reader.line_number();
      if (keyword == "name") {
        name = JoinTokens(t, 1);
      } else {
        Result<AxisConvention> parsed = ParseAxisConvention(JoinTokens(t, 1));
        if (!parsed) return reader.Fail("axes: " + parsed.message());
        axes = *parsed;
      }
    } else if (keyword == "joint") {
      Result<JointLine> joint = ReadJoint(reader);
      if (!joint) return joint.error();
      const std::string prefix = "joint " + QuotedName(joint->name) + ": ";
      if (const auto it = index.find(joint->name); it != index.end()) {
        return reader.Fail(prefix + "name is used by more than one joint (first on line " +
                           std::to_string(lines[it->second]) + ")");
      }
      if (joint->parent.empty()) {
        if (have_root) {
          return reader.Fail(prefix + "is a second root (the first is " + QuotedName(joints[0].name) +
                             " on line " + std::to_string(lines[0]) + "); a skeleton has exactly one root");
        }
        have_root = true;
      } else if (index.find(joint->parent) == index.end()) {
        return reader.Fail(prefix + "parent " + Quoted(joint->parent) +
                           " is not defined above; list parents before children");
      }
      if (joint->rotation) {
        const std::array<double, 4>& r = *joint->rotation;
        const double norm = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]);
        if (!(std::abs(norm - 1.0) <= 1e-3)) {
          return reader.Fail(prefix + "rotation is not a unit quaternion (norm " + std::to_string(norm) +
                             "); give x y z w of a unit quaternion");
        }
      }
      index.emplace(joint->name, joints.size());
      joints.push_back(std::move(*joint));
      lines.push_back(reader.line_number());
    } else {
      return reader.Fail("unknown line " + Quoted(keyword) + " (expected name, axes or joint)");
    }
  }
  if (joints.empty()) {
    return MakeError(where + ":" + std::to_string(reader.line_number()) + ": the file has no joint lines");
  }

  SkeletonBuilder builder(name);
  builder.SetAxes(axes);
  SkeletonFile file;
  for (const JointLine& joint : joints) {
    builder.Add(joint.name, joint.parent, *joint.offset, RestRotation(joint), joint.end);
    file.channel_orders.push_back(joint.channels.value_or(kEulerZXY));
  }
  Result<Skeleton> skeleton = builder.Build(where);
  if (!skeleton) return skeleton.error();
  file.skeleton = std::move(*skeleton);
  return file;
}

Result<SkeletonFile> LoadSkeletonFile(const std::string& path) {
  Result<std::string> text = ReadFile(path);
  if (!text) return text.error();
  return ParseSkeletonFile(*text, path);
}

std::string FormatSkeletonFile(const Skeleton& skeleton) {
  std::string out(kMagic);
  out += " 1\n";
  if (!skeleton.name().empty()) out.append("name ").append(skeleton.name()).append("\n");
  out.append("axes ").append(AxesText(skeleton.axes())).append("\n");
  for (const Joint& joint : skeleton.joints()) {
    out.append("joint ").append(joint.name).append(1, ' ');
    out.append(joint.parent == kNoParent ? std::string("-") : skeleton[joint.parent].name);
    AppendVec3(out, "offset", joint.offset);
    if (joint.rest_rotation != kIdentityQuat) {
      out += " rotation";
      for (float v : {joint.rest_rotation.x, joint.rest_rotation.y, joint.rest_rotation.z, joint.rest_rotation.w}) {
        out += ' ';
        AppendSignificant9(out, v);
      }
    }
    if (joint.end_site) AppendVec3(out, "end", *joint.end_site);
    out += '\n';
  }
  return out;
}

}  // namespace animera
