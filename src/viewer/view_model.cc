// SPDX-License-Identifier: MIT
#include "viewer/view_model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "protocols/drop_reason.h"
#include "viewer/contact_markers.h"

namespace animera::viewer {

void ComputeWorldPose(const Skeleton& skeleton, const AxisConvention& axes, std::span<const Quat> local, int root_joint,
                      Vec3 root_position, WorldPose& out) {
  const size_t n = skeleton.size();
  out.positions.resize(n);
  out.rotations.resize(n);
  // Kinematics in the skeleton's own frame, then every result carried into the display frame: positions
  // by the conversion matrix, rotations conjugated by its orthogonal part (math/axes.h, AxisChange).
  const glm::mat3 to_display = glm::mat3(ConversionMatrix(axes, kDisplayAxes));
  const AxisChange change = AxisChange::Between(axes, kDisplayAxes);
  std::vector<glm::quat> world(n);
  std::vector<glm::vec3> position(n);
  for (size_t j = 0; j < n; ++j) {
    const Joint& joint = skeleton[j];
    const glm::quat q = j < local.size() ? ToGlm(local[j]) : ToGlm(joint.rest_rotation);
    const glm::vec3 offset = static_cast<int>(j) == root_joint ? root_position : joint.offset;
    if (joint.parent == kNoParent) {
      world[j] = q;
      position[j] = offset;
    } else {
      const auto p = static_cast<size_t>(joint.parent);
      world[j] = world[p] * q;
      position[j] = position[p] + world[p] * offset;
    }
    out.positions[j] = to_display * position[j];
    out.rotations[j] = ToGlm(change.Rotation(FromGlm(world[j])));
  }
}

std::array<glm::vec3, 3> DisplayBasis(const AxisConvention& axes) {
  const glm::mat3 to_display = glm::mat3(ConversionMatrix(axes, kDisplayAxes));
  std::array<glm::vec3, 3> basis;
  for (int i = 0; i < 3; ++i) {
    glm::vec3 e(0.0f);
    e[i] = 1.0f;
    basis[static_cast<size_t>(i)] = glm::normalize(to_display * e);
  }
  return basis;
}

std::vector<MappedBone> MappedBones(const Skeleton& source, const Skeleton& target, const Coverage& coverage) {
  std::vector<int> source_of(target.size(), -1);
  for (const auto& [t, s] : coverage.mapped) {
    const int ti = target.Find(t), si = source.Find(s);
    if (ti >= 0 && si >= 0) source_of[static_cast<size_t>(ti)] = si;
  }
  // Each mapped joint's next mapped joints: those whose nearest mapped ancestor it is.
  std::vector<std::vector<int>> next(target.size());
  for (size_t t = 0; t < target.size(); ++t) {
    if (source_of[t] < 0) continue;
    int ancestor = target[t].parent;
    while (ancestor != kNoParent && source_of[static_cast<size_t>(ancestor)] < 0) ancestor = target[static_cast<size_t>(ancestor)].parent;
    if (ancestor != kNoParent) next[static_cast<size_t>(ancestor)].push_back(static_cast<int>(t));
  }
  std::vector<MappedBone> bones;
  for (size_t t = 0; t < target.size(); ++t) {
    if (source_of[t] < 0 || next[t].size() != 1) continue;  // an end, or a branch (hips, chest): no one bone
    const int c = next[t][0];
    const int s = source_of[t], sc = source_of[static_cast<size_t>(c)];
    // Only a source segment down the hierarchy is a bone (a map may cross limbs; that stands out elsewhere).
    if (s == sc || !source.IsAncestorOrSelf(s, sc)) continue;
    bones.push_back({static_cast<int>(t), c, s, sc});
  }
  return bones;
}

std::vector<std::optional<float>> BoneAngles(const WorldPose& source, const WorldPose& target, std::span<const MappedBone> bones,
                                             size_t target_joints) {
  std::vector<std::optional<float>> degrees(target_joints);
  constexpr float kShortest = 1e-5f;  // metres: co-located joints have no direction
  for (const MappedBone& b : bones) {
    const auto at = [](const WorldPose& p, int j) { return p.positions[static_cast<size_t>(j)]; };
    if (static_cast<size_t>(b.target_child) >= target.positions.size() || static_cast<size_t>(b.source_child) >= source.positions.size()) continue;
    const glm::vec3 t = at(target, b.target_child) - at(target, b.target_joint);
    const glm::vec3 s = at(source, b.source_child) - at(source, b.source_joint);
    const float tl = glm::length(t), sl = glm::length(s);
    if (tl < kShortest || sl < kShortest) continue;
    const float cosine = std::clamp(glm::dot(t, s) / (tl * sl), -1.0f, 1.0f);
    degrees[static_cast<size_t>(b.target_joint)] = std::acos(cosine) * 57.29577951f;
  }
  return degrees;
}

std::string JsonString(std::string_view text) {
  std::string out = "\"";
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (u < 0x20) {
      char escaped[8];
      std::snprintf(escaped, sizeof escaped, "\\u%04x", u);
      out += escaped;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

namespace {

void Number(std::string& out, double v) {
  char s[32];
  if (!std::isfinite(v)) v = 0;
  std::snprintf(s, sizeof s, "%.5g", v);
  out += s;
}

void Unsigned(std::string& out, uint64_t v) { out += std::to_string(v); }

template <class T, class F>
void List(std::string& out, const T& items, F&& each) {
  out += '[';
  bool first = true;
  for (const auto& item : items) {
    if (!first) out += ',';
    first = false;
    each(item);
  }
  out += ']';
}

void Names(std::string& out, const std::vector<std::string>& names) {
  List(out, names, [&](const std::string& n) { out += JsonString(n); });
}

// The joints of a skeleton: names, parents, and the display basis of its frame.
void SkeletonFields(std::string& out, const Skeleton& skeleton, const AxisConvention& axes) {
  out += "\"joints\":";
  List(out, skeleton.joints(), [&](const Joint& j) { out += JsonString(j.name); });
  out += ",\"parents\":";
  List(out, skeleton.joints(), [&](const Joint& j) { out += std::to_string(j.parent); });
  // The rest pose's height, so the page can show characters of very different sizes at one size.
  WorldPose rest;
  ComputeWorldPose(skeleton, axes, {}, -1, Vec3(0.0f), rest);
  float low = 0, high = 0;
  for (size_t j = 0; j < rest.positions.size(); ++j) {
    low = j ? std::min(low, rest.positions[j].y) : rest.positions[j].y;
    high = j ? std::max(high, rest.positions[j].y) : rest.positions[j].y;
  }
  out += ",\"height\":";
  Number(out, high - low);
  out += ",\"axes\":" + JsonString(ToString(axes)) + ",\"basis\":";
  List(out, DisplayBasis(axes), [&](const glm::vec3& v) {
    out += '[';
    for (int k = 0; k < 3; ++k) (k ? out += ',' : out), Number(out, v[k]);
    out += ']';
  });
}

}  // namespace

std::string SceneMessage(const engine::ObservedScene& scene, std::span<const std::pair<std::string, std::string>> models,
                         std::span<const std::pair<std::string, std::string>> stream_models) {
  const auto model_in = [](std::span<const std::pair<std::string, std::string>> files, const std::string& key, const char* under) {
    for (const auto& [name, path] : files) {
      if (name == key) return ",\"model\":" + JsonString(under + name);
    }
    return std::string();
  };
  const auto model = [&](const std::string& character) { return model_in(models, character, "/characters/"); };
  std::string out = "{\"type\":\"scene\",\"version\":";
  Unsigned(out, scene.version);
  out += ",\"streams\":";
  List(out, scene.streams, [&](const engine::ObservedStream& s) {
    out += "{\"name\":" + JsonString(s.name) + ",\"character\":" + JsonString(s.character) + ",\"skeleton\":" + JsonString(s.skeleton->name()) + model_in(stream_models, s.name, "/streams/") + ",";
    SkeletonFields(out, *s.skeleton, s.skeleton->axes());
    out += '}';
  });
  out += ",\"targets\":";
  List(out, scene.outputs, [&](const engine::ObservedOutput& o) {
    out += "{\"id\":" + JsonString(std::to_string(o.id)) + ",\"stream\":" + JsonString(o.stream) +
           ",\"character\":" + JsonString(o.character) + ",\"skeleton\":" + JsonString(o.target->name()) + ",\"format\":" + JsonString(o.format->name) +
           ",\"delivery\":" + JsonString(timing::FormatDelivery(o.delivery)) + model(o.character) +
           ",\"subscriptions\":" + std::to_string(o.subscriptions) + ",\"destinations\":" + std::to_string(o.destinations) + ",";
    SkeletonFields(out, *o.target, o.target_axes);
    const Coverage& c = o.coverage;
    out += ",\"coverage\":{\"summary\":" + JsonString(c.Summary()) + ",\"map\":" + JsonString(c.map_description) + ",\"mapped\":";
    List(out, c.mapped, [&](const auto& pair) { out += "[" + JsonString(pair.first) + "," + JsonString(pair.second) + "]"; });
    out += ",\"unmapped\":";
    Names(out, c.unmapped_targets);
    out += ",\"unused\":";
    Names(out, c.unused_sources);
    out += ",\"chains\":";
    List(out, c.chains, [&](const auto& chain) {
      out += "[" + JsonString(chain.first) + ",";
      Names(out, chain.second);
      out += "]";
    });
    out += '}';
    ContactSceneField(out, o);
    out += '}';
  });
  return out + "}";
}

namespace {

void PoseFields(std::string& out, const PoseView& v) {
  out += "\"writes\":";
  Unsigned(out, v.writes);
  out += ",\"p\":";
  out += '[';
  for (size_t j = 0; j < v.pose->positions.size(); ++j) {
    for (int k = 0; k < 3; ++k) {
      if (j || k) out += ',';
      Number(out, v.pose->positions[j][k]);
    }
  }
  out += "],\"q\":[";
  for (size_t j = 0; j < v.pose->rotations.size(); ++j) {
    const glm::quat& q = v.pose->rotations[j];
    for (const float c : {q.x, q.y, q.z, q.w}) {
      if (out.back() != '[') out += ',';
      Number(out, c);
    }
  }
  out += ']';
}

}  // namespace

std::string FrameMessage(uint64_t tick, std::span<const PoseView> streams, std::span<const PoseView> targets, std::string_view player) {
  std::string out = "{\"type\":\"frame\",\"tick\":";
  Unsigned(out, tick);
  out += ",\"streams\":";
  List(out, streams, [&](const PoseView& v) {
    out += "{\"name\":" + JsonString(v.key) + ",";
    PoseFields(out, v);
    out += '}';
  });
  out += ",\"targets\":";
  List(out, targets, [&](const PoseView& v) {
    out += "{\"id\":" + JsonString(v.key) + ",";
    PoseFields(out, v);
    out += ",\"fidelity\":";
    List(out, *v.fidelity, [&](const std::optional<float>& d) {
      if (d) Number(out, *d);
      else out += "null";
    });
    ContactFrameField(out, v.feet);
    out += '}';
  });
  out += ",\"player\":";
  out += player;
  return out + "}";
}

std::string StatsMessage(const StatsInfo& now, const StatsInfo& before, double seconds) {
  std::string out = "{\"type\":\"stats\",\"uptime_ns\":";
  Unsigned(out, now.uptime_ns);
  for (const auto& [name, value] : {std::pair<const char*, uint64_t>{"datagrams_in", now.datagrams_in}, {"frames_in", now.frames_in},
                                    {"frames_out", now.frames_out}, {"subscribers", now.subscribers}, {"outputs", now.outputs},
                                    {"streams_total", now.streams_total}}) {
    out += std::string(",\"") + name + "\":";
    Unsigned(out, value);
  }
  const bool rates = seconds > 0 && now.frames_in >= before.frames_in && now.frames_out >= before.frames_out;
  out += ",\"frames_in_per_s\":";
  Number(out, rates ? static_cast<double>(now.frames_in - before.frames_in) / seconds : 0.0);
  out += ",\"frames_out_per_s\":";
  Number(out, rates ? static_cast<double>(now.frames_out - before.frames_out) / seconds : 0.0);
  out += ",\"latency\":";
  List(out, now.latency, [&](const StageLatencyInfo& l) {
    out += "{\"stage\":" + JsonString(l.stage) + ",\"count\":" + std::to_string(l.count) + ",\"p50_ns\":" + std::to_string(l.p50_ns) +
           ",\"p90_ns\":" + std::to_string(l.p90_ns) + ",\"p99_ns\":" + std::to_string(l.p99_ns) + ",\"max_ns\":" + std::to_string(l.max_ns) + "}";
  });
  out += ",\"drops\":";
  List(out, now.drops, [&](const std::pair<std::string, uint64_t>& d) {
    out += "{\"reason\":" + JsonString(d.first) + ",\"count\":" + std::to_string(d.second) +
           ",\"description\":" + JsonString(DropReasonDescription(std::string_view(d.first))) + "}";
  });
  out += ",\"streams\":";
  List(out, now.streams, [&](const StreamInfo& s) {
    out += "{\"name\":" + JsonString(s.name) + ",\"frames\":" + std::to_string(s.frames) + ",\"gaps\":" + std::to_string(s.gaps) +
           ",\"restarts\":" + std::to_string(s.restarts) + ",\"stale\":" + (s.stale ? "true" : "false") +
           ",\"subscribers\":" + std::to_string(s.subscribers) + "}";
  });
  return out + "}";
}

}  // namespace animera::viewer
