// SPDX-License-Identifier: MIT
// An FBX take sampled into a clip: its channels bound to models, their keys sampled (key_sampling.h)
// at the file's frame rate, each frame the joints' local rotations and the root's position.
#include <algorithm>
#include <cmath>
#include <span>
#include <type_traits>

#include <glm/gtc/matrix_transform.hpp>

#include "base/text_reader.h"
#include "io/key_sampling.h"
#include "io/scene_reader.h"

namespace animera::fbx {
namespace {

// A channel's keys in the sampler's form (key_sampling.h): lerp and slerp between keys, held before the
// first and after the last. An empty track (no times): the channel has no such keys.
struct ChannelKeys {
  KeyTrack position, rotation, scaling;
};

// A channel's keys of one kind (aiVectorKey: x y z; aiQuatKey: x y z w) as the sampler takes them.
template <class Key>
KeyTrack TrackOf(const Key* keys, unsigned count) {
  constexpr bool kRotation = std::is_same_v<Key, aiQuatKey>;
  KeyTrack track;
  track.width = kRotation ? 4 : 3;
  track.times.reserve(count);
  track.values.reserve(static_cast<size_t>(track.width) * count);
  for (unsigned k = 0; k < count; ++k) {
    const auto& v = keys[k].mValue;
    track.times.push_back(keys[k].mTime);
    if constexpr (kRotation) {
      track.values.insert(track.values.end(), {v.x, v.y, v.z, v.w});
    } else {
      track.values.insert(track.values.end(), {v.x, v.y, v.z});
    }
  }
  return track;
}

ChannelKeys KeysOf(const aiNodeAnim& c) {
  return {TrackOf(c.mPositionKeys, c.mNumPositionKeys), TrackOf(c.mRotationKeys, c.mNumRotationKeys),
          TrackOf(c.mScalingKeys, c.mNumScalingKeys)};
}

}  // namespace

// The keys one take has for one model: its Binding's channels, converted once for the take.
struct ModelKeys {
  std::optional<ChannelKeys> whole;
  std::vector<std::optional<ChannelKeys>> parts;
};

namespace {

ModelKeys KeysOf(const Binding& binding) {
  ModelKeys keys;
  if (binding.whole != nullptr) keys.whole = KeysOf(*binding.whole);
  keys.parts.resize(binding.parts.size());
  for (size_t i = 0; i < binding.parts.size(); ++i) {
    if (binding.parts[i] != nullptr) keys.parts[i] = KeysOf(*binding.parts[i]);
  }
  return keys;
}

}  // namespace

std::pair<int, int> SceneReader::ResolveChannel(const std::string& channel_name, bool prefer_joints) const {
  std::string base = channel_name, kind;
  if (const size_t tag = channel_name.find(kHelperTag); tag != std::string::npos) {
    base = channel_name.substr(0, tag);
    kind = channel_name.substr(tag + kHelperTag.size());
  }
  std::vector<int> candidates = ModelsNamed(base);
  // Names may repeat (Blender writes a mesh object and a bone of the same name); the joint, or the one
  // that carries no mesh, is the one a take animates.
  auto keep = [&](auto predicate) {
    std::vector<int> kept;
    for (int c : candidates) {
      if (predicate(c)) kept.push_back(c);
    }
    if (!kept.empty()) candidates = kept;
  };
  if (candidates.size() > 1 && prefer_joints) keep([&](int c) { return joint_of_[c] >= 0; });
  if (candidates.size() > 1) keep([&](int c) { return models_[c].node->mNumMeshes == 0; });
  if (candidates.size() != 1) return {-1, -1};
  const int model = candidates[0];
  if (kind.empty()) return {model, -1};
  const std::vector<Part>& parts = models_[model].parts;
  for (size_t i = 0; i < parts.size(); ++i) {
    if (parts[i].kind == kind) return {model, static_cast<int>(i)};
  }
  return {-1, -1};
}

std::vector<Binding> SceneReader::Bind(const aiAnimation& take, std::vector<std::string>* unresolved) const {
  std::vector<Binding> bindings(models_.size());
  for (size_t m = 0; m < models_.size(); ++m) bindings[m].parts.assign(models_[m].parts.size(), nullptr);
  for (unsigned c = 0; c < take.mNumChannels; ++c) {
    const aiNodeAnim* channel = take.mChannels[c];
    if (channel == nullptr) continue;
    const auto [model, part] = ResolveChannel(channel->mNodeName.C_Str(), !joint_of_.empty());
    if (model < 0) {
      if (unresolved != nullptr) unresolved->push_back(channel->mNodeName.C_Str());
      continue;
    }
    if (part < 0) bindings[model].whole = channel;
    else bindings[model].parts[part] = channel;
  }
  return bindings;
}

dmat4 SceneReader::Evaluate(int model, const ModelKeys& keys, double ticks) const {
  const Model& m = models_[model];
  if (keys.whole) {
    const ChannelKeys& c = *keys.whole;
    const Rigid rest = Decompose(m.local);
    const dvec3 t = c.position.times.empty() ? rest.position : SampleVector(c.position, ticks);
    const dquat r = c.rotation.times.empty() ? rest.rotation : SampleRotation(c.rotation, ticks);
    const dvec3 s = c.scaling.times.empty() ? rest.scale : SampleVector(c.scaling, ticks);
    dmat4 rotation = glm::mat4_cast(r);
    // assimp 5.2 writes one channel for a model whose only extra components are pre and post rotations,
    // with rotation keys Pre * R * Post, while FBX (and assimp's own PostRotation helper node, which
    // holds Post^-1) means Pre * R * Post^-1. Multiplying by the helper's matrix twice makes it so.
    for (const Part& part : m.parts) {
      if (part.kind == "PostRotation") rotation = rotation * part.matrix * part.matrix;
    }
    return glm::translate(dmat4(1.0), t) * rotation * glm::scale(dmat4(1.0), s);
  }
  dmat4 local(1.0);
  for (size_t i = 0; i < m.parts.size(); ++i) {
    const Part& part = m.parts[i];
    const ChannelKeys* c = i < keys.parts.size() && keys.parts[i] ? &*keys.parts[i] : nullptr;
    if (c == nullptr) {
      local = local * part.matrix;
    } else if (IsRotationKind(part.kind) && !c->rotation.times.empty()) {
      local = local * glm::mat4_cast(SampleRotation(c->rotation, ticks));
    } else if (part.kind == "Scaling" && !c->scaling.times.empty()) {
      local = local * glm::scale(dmat4(1.0), SampleVector(c->scaling, ticks));
    } else if (!IsRotationKind(part.kind) && part.kind != "Scaling" && !c->position.times.empty()) {
      local = local * glm::translate(dmat4(1.0), SampleVector(c->position, ticks));
    } else {
      local = local * part.matrix;
    }
  }
  return local;
}

Result<Motion> SceneReader::SampleTake(const aiAnimation& take, const std::string& take_name) {
  const std::string where = where_ + ": take " + QuotedName(take_name);
  // The file's frame rate: assimp gives ticks as frames at the FBX TimeMode's rate. TimeMode "default"
  // names none (assimp then counts seconds); FBX's default is 30 frames a second.
  double frame_mode = -1;
  MetaNumber(scene_, "FrameRate", frame_mode);
  double ticks_per_second = take.mTicksPerSecond;
  double fps = ticks_per_second;
  if (!(ticks_per_second > 0) || !std::isfinite(ticks_per_second)) ticks_per_second = 1;
  if (frame_mode == 0 || !(fps >= 1) || !std::isfinite(fps)) {
    fps = 30;
    warnings_.push_back(where + ": the file names no frame rate; sampled at 30 frames a second");
  }
  const double seconds = take.mDuration / ticks_per_second;
  if (!std::isfinite(seconds) || seconds < 0) {
    return MakeError(where + ": its duration " + Number(take.mDuration) + " is not a time");
  }
  const double frames_exact = std::floor(seconds * fps + 1e-6) + 1;
  if (frames_exact > static_cast<double>(kMaxFrames) || frames_exact * static_cast<double>(joints_.size()) > static_cast<double>(kMaxSamples)) {
    return MakeError(where + ": " + Number(frames_exact) + " frames of " + std::to_string(joints_.size()) +
                     " joints is more than this reader takes");
  }
  const size_t frames = static_cast<size_t>(frames_exact);

  std::vector<std::string> unresolved;
  const std::vector<Binding> bindings = Bind(take, &unresolved);
  for (unsigned c = 0; c < take.mNumChannels; ++c) {
    const aiNodeAnim* ch = take.mChannels[c];
    if (ch == nullptr) continue;
    auto finite_keys = [](const auto* keys, unsigned count, auto finite) {
      for (unsigned k = 0; k < count; ++k) {
        if (!std::isfinite(keys[k].mTime) || !finite(keys[k].mValue)) return false;
      }
      return true;
    };
    auto vec_ok = [](const aiVector3D& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); };
    auto quat_ok = [](const aiQuaternion& q) {
      return std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z) && std::isfinite(q.w) &&
             q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w > 1e-12;
    };
    if (!finite_keys(ch->mPositionKeys, ch->mNumPositionKeys, vec_ok) ||
        !finite_keys(ch->mScalingKeys, ch->mNumScalingKeys, vec_ok) ||
        !finite_keys(ch->mRotationKeys, ch->mNumRotationKeys, quat_ok)) {
      return MakeError(where + ": node " + QuotedName(ch->mNodeName.C_Str()) + ": a key is not finite");
    }
  }

  std::vector<ModelKeys> keys(models_.size());
  for (size_t m = 0; m < models_.size(); ++m) {
    if (bindings[m].animated()) keys[m] = KeysOf(bindings[m]);
  }

  // Which models move: the joints and what lies above the root (folded into it).
  std::vector<int> above;  // root's ancestors, outermost first
  for (int m = models_[joints_[0]].parent; m >= 0; m = models_[m].parent) above.insert(above.begin(), m);
  const dmat4 above_rest = above.empty() ? dmat4(1.0) : models_[above.back()].world;

  Motion motion;
  motion.frame_time = 1.0 / fps;
  motion.joint_count = joints_.size();
  motion.rotations.resize(frames * joints_.size());
  motion.root_positions.resize(frames);
  std::vector<Rigid> rest(joints_.size());
  std::vector<dmat4> rest_local(joints_.size());  // what a joint without a channel keeps
  for (size_t j = 0; j < joints_.size(); ++j) {
    rest[j] = Decompose(rest_world_[j]);
    rest_local[j] = j == 0 ? glm::inverse(above_rest) * rest_world_[0]
                           : glm::inverse(rest_world_[joint_of_[models_[joints_[j]].parent]]) * rest_world_[j];
  }
  std::vector<dmat4> world(joints_.size());
  std::vector<double> moved(joints_.size(), 0.0);
  std::vector<bool> rescaled(joints_.size(), false), skewed(joints_.size(), false);
  for (size_t f = 0; f < frames; ++f) {
    const double ticks = static_cast<double>(f) / fps * ticks_per_second;
    dmat4 top(1.0);
    for (int m : above) top = top * (bindings[m].animated() ? Evaluate(m, keys[m], ticks) : models_[m].local);
    for (size_t j = 0; j < joints_.size(); ++j) {
      const int m = joints_[j];
      const dmat4 local = bindings[m].animated() ? Evaluate(m, keys[m], ticks) : rest_local[j];
      world[j] = j == 0 ? top * local : world[joint_of_[models_[m].parent]] * local;
      if (!IsFinite(world[j])) return MakeError(where + ": node " + QuotedName(models_[m].name) + ": frame " +
                                                std::to_string(f) + " is not finite");
    }
    std::span<Quat> out = motion.Frame(f);
    std::vector<Rigid> parts(joints_.size());
    for (size_t j = 0; j < joints_.size(); ++j) {
      parts[j] = Decompose(world[j]);
      if (parts[j].singular) {
        return MakeError(where + ": node " + QuotedName(models_[joints_[j]].name) + ": frame " + std::to_string(f) +
                         " scales it to nothing");
      }
      const int p = j == 0 ? -1 : joint_of_[models_[joints_[j]].parent];
      const dquat parent_rotation = p < 0 ? dquat(1, 0, 0, 0) : parts[p].rotation;
      // w >= 0 on the first frame, then the hemisphere of the frame before, so a clip never flips sign.
      Quat q = Canonical(glm::conjugate(parent_rotation) * parts[j].rotation);
      if (f > 0) {
        const Quat& before = motion.Frame(f - 1)[j];
        if (q.x * before.x + q.y * before.y + q.z * before.z + q.w * before.w < 0) q = Quat{-q.x, -q.y, -q.z, -q.w};
      }
      out[j] = q;
      if (j == 0) {
        motion.root_positions[f] = Vec3(parts[j].position);
        continue;
      }
      const dvec3 offset = glm::conjugate(parent_rotation) * (parts[j].position - parts[p].position);
      const dvec3 rest_offset = glm::conjugate(rest[p].rotation) * (rest[j].position - rest[p].position);
      moved[j] = std::max(moved[j], glm::length(offset - rest_offset) / std::max(1.0, glm::length(rest_offset)));
      const double scale_now = Mean(parts[j].scale) / Mean(parts[p].scale);
      const double scale_rest = Mean(rest[j].scale) / Mean(rest[p].scale);
      if (std::abs(scale_now - scale_rest) > kScaleTolerance * scale_rest) rescaled[j] = true;
      if (!Uniform(parts[j].scale) && Uniform(rest[j].scale)) skewed[j] = true;
    }
  }
  std::vector<std::string> moved_names, scaled_names;
  for (size_t j = 1; j < joints_.size(); ++j) {
    if (moved[j] > kPoseLength) moved_names.push_back(models_[joints_[j]].name);
    if (rescaled[j] || skewed[j]) scaled_names.push_back(models_[joints_[j]].name);
  }
  if (!moved_names.empty()) {
    warnings_.push_back(where + ": moves " + NameList(moved_names) +
                        " away from the rest offset (a translation, or a turn about a pivot); only the root's "
                        "translation is kept");
  }
  if (!scaled_names.empty()) {
    warnings_.push_back(where + ": scales " + NameList(scaled_names) + "; scale is not kept, only rotations");
  }
  if (!unresolved.empty()) {
    warnings_.push_back(where + ": " + std::to_string(unresolved.size()) +
                        " channels animate no single node and are ignored (" + NameList(unresolved) + ")");
  }
  return motion;
}

}  // namespace animera::fbx
