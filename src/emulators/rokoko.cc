// SPDX-License-Identifier: MIT
//
// Rokoko Studio's live stream (docs/suits.md, "Rokoko Studio Live"), JSON v3:
//
//   {"version":3,"fps":F,"scene":{"timestamp":S,"actors":[{"name","color","meta","dimensions","body"
//    [,"face"]}],"props":[...]}}
//
// Each body joint is {"position":{x,y,z},"rotation":{x,y,z,w}}, both world values in Unity's axes, in the
// order of Studio's serializer; the rotation is the joint's world rotation against Studio's Smartsuit
// T-pose: a performer standing in that T-pose sends the table's rotations. A character whose rest pose
// is another one is streamed with each joint's rotation carried over: W_studio = W W_rest^-1 T. The toe
// ends and finger tips Studio streams take their joint's rotation (the table gives them none) and sit
// at its end site. The scene timestamp is the frame's time in seconds; fps is the rate frames come at.
#include "emulators/rokoko.h"

#include <lz4frame.h>

#include <charconv>
#include <cmath>
#include <optional>

namespace animera::emulators {
namespace {

// One joint Studio streams: its name, its parent's, and its Smartsuit T-pose world rotation.
struct StudioJoint {
  std::string name, parent;
  glm::dquat tpose;
  bool tip = false;  // a toe end or finger tip: no joint of its own
};

glm::dquat Table(double x, double y, double z, double w) { return glm::normalize(glm::dquat(w, x, y, z)); }

// Studio's joints in its serializer's order. The table is written for the left side; the right side is
// its mirror image through x = 0, which in Unity's axes takes a rotation (x, y, z, w) to (x, -y, -z, w).
std::vector<StudioJoint> StudioJoints() {
  const glm::dquat up = Table(0, 0, 1, 0), arm = Table(-0.5, -0.5, 0.5, -0.5);
  const glm::dquat shoulder = Table(0, 0, 0.707, -0.707), leg = Table(0, 0.707, 0, 0.707), foot = Table(0, 0.707, -0.707, 0);
  const glm::dquat thumb_proximal = Table(-0.561, -0.701, 0.430, -0.092), thumb = Table(-0.653, -0.653, 0.271, -0.271);
  std::vector<StudioJoint> joints = {{"hip", "", Table(0, 0, 0, 1)}, {"spine", "hip", up}, {"chest", "spine", up},
                                     {"neck", "chest", up}, {"head", "neck", up}};
  const char* const sides[] = {"left", "right"};
  const auto sided = [](const std::string& side, glm::dquat left) {
    return side == "left" ? left : glm::dquat(left.w, left.x, -left.y, -left.z);
  };
  for (const std::string side : sides) {
    joints.push_back({side + "Shoulder", "chest", sided(side, shoulder)});
    joints.push_back({side + "UpperArm", side + "Shoulder", sided(side, arm)});
    joints.push_back({side + "LowerArm", side + "UpperArm", sided(side, arm)});
    joints.push_back({side + "Hand", side + "LowerArm", sided(side, arm)});
  }
  for (const std::string side : sides) {
    joints.push_back({side + "UpLeg", "hip", sided(side, leg)});
    joints.push_back({side + "Leg", side + "UpLeg", sided(side, leg)});
    joints.push_back({side + "Foot", side + "Leg", sided(side, foot)});
    joints.push_back({side + "Toe", side + "Foot", sided(side, foot)});
    joints.push_back({side + "ToeEnd", side + "Toe", sided(side, foot), true});
  }
  for (const std::string side : sides) {
    for (const std::string finger : {"Thumb", "Index", "Middle", "Ring", "Little"}) {
      std::string parent = side + "Hand";
      for (const std::string segment : {"Proximal", "Medial", "Distal", "Tip"}) {
        const glm::dquat t = finger != "Thumb" ? arm : segment == "Proximal" ? thumb_proximal : thumb;
        joints.push_back({side + finger + segment, parent, sided(side, t), segment == "Tip"});
        parent = side + finger + segment;
      }
    }
  }
  return joints;
}

// The ARKit blend shapes a Studio face carries.
constexpr const char* kBlendShapes[] = {
    "eyeBlinkLeft", "eyeLookDownLeft", "eyeLookInLeft", "eyeLookOutLeft", "eyeLookUpLeft", "eyeSquintLeft", "eyeWideLeft",
    "eyeBlinkRight", "eyeLookDownRight", "eyeLookInRight", "eyeLookOutRight", "eyeLookUpRight", "eyeSquintRight",
    "eyeWideRight", "jawForward", "jawLeft", "jawRight", "jawOpen", "mouthClose", "mouthFunnel", "mouthPucker", "mouthLeft",
    "mouthRight", "mouthSmileLeft", "mouthSmileRight", "mouthFrownLeft", "mouthFrownRight", "mouthDimpleLeft",
    "mouthDimpleRight", "mouthStretchLeft", "mouthStretchRight", "mouthRollLower", "mouthRollUpper", "mouthShrugLower",
    "mouthShrugUpper", "mouthPressLeft", "mouthPressRight", "mouthLowerDownLeft", "mouthLowerDownRight", "mouthUpperUpLeft",
    "mouthUpperUpRight", "browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft", "browOuterUpRight", "cheekPuff",
    "cheekSquintLeft", "cheekSquintRight", "noseSneerLeft", "noseSneerRight", "tongueOut"};
static_assert(std::size(kBlendShapes) == 52);

// JSON text built in one string whose capacity is kept from frame to frame.
class Json {
 public:
  Json() { text_.reserve(kReserved); }
  // A scene of a few actors fits without the text growing.
  static constexpr size_t kReserved = size_t{1} << 16;
  void Clear() { text_.clear(); }
  Json& Raw(std::string_view s) {
    text_ += s;
    return *this;
  }
  Json& Key(std::string_view key) {
    if (!text_.empty() && text_.back() != '{' && text_.back() != '[') text_ += ',';
    return String(key).Raw(":");
  }
  // Names are ours or the caller's actor names: quotes and backslashes escaped, control bytes dropped.
  Json& String(std::string_view s, std::string_view more = {}) {
    text_ += '"';
    for (const std::string_view part : {s, more}) {
      for (const char c : part) {
        if (c == '"' || c == '\\') text_ += '\\';
        if (static_cast<unsigned char>(c) >= 0x20) text_ += c;
      }
    }
    text_ += '"';
    return *this;
  }
  template <typename T>
  Json& Number(T v) {
    char buffer[32];
    const auto result = std::to_chars(buffer, buffer + sizeof buffer, v);
    text_.append(buffer, result.ptr);
    return *this;
  }
  Json& Vector(std::string_view key, const glm::dvec3& v) {
    Key(key).Raw("{").Key("x").Number(static_cast<float>(v.x)).Key("y").Number(static_cast<float>(v.y));
    return Key("z").Number(static_cast<float>(v.z)).Raw("}");
  }
  Json& Rotation(const glm::dquat& q) {
    Key("rotation").Raw("{").Key("x").Number(static_cast<float>(q.x)).Key("y").Number(static_cast<float>(q.y));
    return Key("z").Number(static_cast<float>(q.z)).Key("w").Number(static_cast<float>(q.w)).Raw("}");
  }
  const std::string& text() const { return text_; }

 private:
  std::string text_;
};

class Rokoko final : public Emulator {
 public:
  // Where each joint Studio streams comes from: a joint of the skeleton, or the end site of one (a tip).
  struct Source {
    size_t studio;   // index in StudioJoints()
    size_t joint;    // the skeleton joint (for a tip, the joint it ends)
    bool tip;
    glm::dquat correction;  // W_rest^-1 T of `joint`
  };

  Rokoko(const Skeleton& skeleton, const Actor& actor, const RokokoScene& scene, std::vector<StudioJoint> studio,
         std::vector<Source> sources, bool body, bool left, bool right)
      : skeleton_(skeleton), actor_(actor), scene_(scene), studio_(std::move(studio)), sources_(std::move(sources)),
        body_(body), left_(left), right_(right), world_(skeleton.size()), at_(skeleton.size()) {
    const RestPose rest = ComputeRestPose(skeleton_);
    hip_height_ = rest.world_position[0].y;
    const int head = skeleton_.Find("head");
    total_height_ = head < 0 ? hip_height_ * 1.84
                             : (rest.world_position[head] +
                                rest.world_rotation[head] * glm::dvec3(skeleton_[head].end_site.value_or(Vec3(0.0f)))).y;
  }

  void Describe(Datagrams&) override {}  // Studio sends no skeleton

  void Encode(const Frame& frame, Datagrams& out) override {
    for (size_t j = 0; j < skeleton_.size(); ++j) {
      const Joint& joint = skeleton_[j];
      const glm::dquat local = ToGlmD(frame.rotations[j]);
      if (joint.parent == kNoParent) {
        world_[j] = local;
        at_[j] = glm::dvec3(frame.root_position);
      } else {
        world_[j] = world_[joint.parent] * local;
        at_[j] = at_[joint.parent] + world_[joint.parent] * glm::dvec3(joint.offset);
      }
    }
    // Studio states its configured rate; ours is the rate frames come at, once two have come.
    const double fps = frame.index > 0 && frame.time_ns > 0 ? std::round(static_cast<double>(frame.index) * 1e9 / static_cast<double>(frame.time_ns)) : 60;
    json_.Clear();
    json_.Raw("{").Key("version").Number(3).Key("fps").Number(std::max(1.0, fps));
    json_.Key("scene").Raw("{").Key("timestamp").Number(static_cast<double>(frame.time_ns) * 1e-9);
    json_.Key("actors").Raw("[");
    WriteActor(actor_.name, glm::dvec3(0.0));
    for (size_t k = 0; k < scene_.more_actors.size(); ++k) WriteActor(scene_.more_actors[k], glm::dvec3(1.0 + static_cast<double>(k), 0, 0));
    json_.Raw("]").Key("props").Raw("[");
    for (size_t p = 0; p < scene_.props; ++p) {
      json_.Raw(p == 0 ? "{" : ",{").Key("name").Raw("\"Prop ").Number(p + 1).Raw("\"").Key("color").Raw("[200,200,200]");
      json_.Key("type").Number(0).Vector("position", glm::dvec3(0.5 * static_cast<double>(p), 1.0, 0.5)).Rotation(glm::dquat(1, 0, 0, 0));
      json_.Raw("}");
    }
    json_.Raw("]}}");

    std::vector<uint8_t>& bytes = out.Add();
    const std::string& text = json_.text();
    LZ4F_preferences_t preferences{};
    bytes.reserve(LZ4F_compressFrameBound(Json::kReserved, &preferences));
    if (!scene_.lz4) {
      bytes.assign(text.begin(), text.end());
      return;
    }
    bytes.resize(LZ4F_compressFrameBound(text.size(), &preferences));
    const size_t size = LZ4F_compressFrame(bytes.data(), bytes.size(), text.data(), text.size(), &preferences);
    bytes.resize(LZ4F_isError(size) ? 0 : size);
  }

 private:
  void WriteActor(const std::string& name, const glm::dvec3& shift) {
    const bool first = json_.text().back() == '[';
    json_.Raw(first ? "{" : ",{").Key("name").String(name).Key("color").Raw("[255,110,30]");
    json_.Key("meta").Raw("{").Key("hasGloves").Raw(left_ || right_ ? "true" : "false");
    json_.Key("hasLeftGlove").Raw(left_ ? "true" : "false").Key("hasRightGlove").Raw(right_ ? "true" : "false");
    json_.Key("hasBody").Raw(body_ ? "true" : "false").Key("hasFace").Raw(scene_.face ? "true" : "false").Raw("}");
    json_.Key("dimensions").Raw("{").Key("totalHeight").Number(static_cast<float>(total_height_));
    json_.Key("hipHeight").Number(static_cast<float>(hip_height_)).Raw("}");
    json_.Key("body").Raw("{");
    for (const Source& s : sources_) {
      const Joint& joint = skeleton_[s.joint];
      glm::dvec3 at = at_[s.joint] + shift;
      if (s.tip && joint.end_site) at += world_[s.joint] * glm::dvec3(*joint.end_site);
      json_.Key(studio_[s.studio].name).Raw("{").Vector("position", at).Rotation(world_[s.joint] * s.correction).Raw("}");
    }
    json_.Raw("}");
    if (scene_.face) {
      json_.Key("face").Raw("{").Key("faceId").String(name, " face");
      for (const char* shape : kBlendShapes) json_.Key(shape).Number(0);
      json_.Raw("}");
    }
    json_.Raw("}");
  }

  const Skeleton skeleton_;
  const Actor actor_;
  const RokokoScene scene_;
  const std::vector<StudioJoint> studio_;
  const std::vector<Source> sources_;
  const bool body_, left_, right_;
  double hip_height_ = 0, total_height_ = 0;
  std::vector<glm::dquat> world_;
  std::vector<glm::dvec3> at_;
  Json json_;
};

}  // namespace

Result<std::unique_ptr<Emulator>> MakeRokokoScene(const Skeleton& skeleton, const Actor& actor, const RokokoScene& scene) {
  const std::string where = "rokoko: " + skeleton.name();
  const AxisConvention& axes = skeleton.axes();
  if (axes.up != Axis::kPosY || axes.forward != Axis::kPosZ || axes.handedness != Handedness::kLeft || axes.units_per_meter != 1.0) {
    return MakeError(where + " is not in Unity's axes and metres, which Studio streams");
  }
  if (skeleton.empty() || skeleton[0].name != "hip") return MakeError(where + " is not rooted at Studio's hip");
  std::vector<StudioJoint> studio = StudioJoints();
  const auto studio_index = [&](const std::string& name) -> int {
    for (size_t i = 0; i < studio.size(); ++i) {
      if (studio[i].name == name) return static_cast<int>(i);
    }
    return -1;
  };
  for (const Joint& j : skeleton.joints()) {
    const int s = studio_index(j.name);
    if (s < 0) return MakeError(where + ": joint '" + j.name + "' is not one Studio streams");
    const std::string parent = j.parent == kNoParent ? "" : skeleton[j.parent].name;
    if (studio[s].parent != parent) return MakeError(where + ": joint '" + j.name + "' hangs from '" + parent + "', not '" + studio[s].parent + "'");
  }
  const RestPose rest = ComputeRestPose(skeleton);
  std::vector<Rokoko::Source> sources;
  for (size_t s = 0; s < studio.size(); ++s) {
    int joint = skeleton.Find(studio[s].name);
    bool tip = false;
    if (joint < 0 && studio[s].tip) {
      joint = skeleton.Find(studio[s].parent);
      tip = true;
    }
    if (joint < 0) continue;
    // The tip's T-pose is its joint's, so one correction serves both.
    sources.push_back({s, static_cast<size_t>(joint), tip, glm::conjugate(rest.world_rotation[joint]) * studio[s].tpose});
  }
  const auto all = [&](size_t first, size_t last) {
    for (size_t s = first; s < last; ++s) {
      if (!studio[s].tip && skeleton.Find(studio[s].name) < 0) return false;
    }
    return true;
  };
  // Studio's order: 5 spine joints, 2 arms of 4, 2 legs of 5 (with the toe end), then 2 hands of 20.
  const bool body = all(0, 23), left = all(23, 43), right = all(43, 63);
  return std::unique_ptr<Emulator>(std::make_unique<Rokoko>(skeleton, actor, scene, std::move(studio), std::move(sources), body, left, right));
}

Result<std::unique_ptr<Emulator>> MakeRokoko(const Skeleton& skeleton, const Actor& actor) { return MakeRokokoScene(skeleton, actor, {}); }

Result<std::unique_ptr<Emulator>> MakeRokokoJson(const Skeleton& skeleton, const Actor& actor) {
  RokokoScene scene;
  scene.lz4 = false;
  return MakeRokokoScene(skeleton, actor, scene);
}

}  // namespace animera::emulators
