// SPDX-License-Identifier: MIT
//
// What the parts of the FBX reader share (scene.cc, scene_settings.cc, scene_take.cc): assimp's scene
// as models, the reader's state, and the transform arithmetic they all use. Not for use outside io.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include <assimp/scene.h>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat4x4.hpp>

#include "base/result.h"
#include "base/text_reader.h"
#include "io/formats.h"
#include "math/axes.h"

namespace animera::fbx {

using glm::dmat4;
using glm::dquat;
using glm::dvec3;

// assimp names the nodes it makes for one FBX model's transform components "<model>_$AssimpFbx$_<component>".
inline constexpr std::string_view kHelperTag = "_$AssimpFbx$_";

// Guards against files that would take more memory than any character needs.
inline constexpr size_t kMaxFrames = 1'000'000;
inline constexpr size_t kMaxSamples = 20'000'000;  // frames times joints: 320 MB of rotations

// Differences below these are the same pose (radians; a fraction of the offset, at least of one unit).
inline constexpr double kPoseAngle = 1e-4;
inline constexpr double kPoseLength = 1e-4;
inline constexpr double kScaleTolerance = 1e-4;

// Names joined with ", ", at most eight, then how many more.
std::string NameList(const std::vector<std::string>& names);
// A number for a message, in six significant digits.
std::string Number(double value);
dmat4 FromAssimp(const aiMatrix4x4& m);
// The same rotation with w >= 0, so that files and printouts read the same way every time.
Quat Canonical(const dquat& q);
bool IsFinite(const dmat4& m);

// A transform taken apart: the nearest rotation (polar decomposition), the translation, the length of each
// axis, and whether it mirrors (then the rotation is that of the matrix with its X axis flipped back).
struct Rigid {
  dquat rotation{1, 0, 0, 0};
  dvec3 position{0.0};
  dvec3 scale{1.0};
  bool mirrored = false;
  bool singular = false;
};
Rigid Decompose(const dmat4& m);
// The three scales agree within kScaleTolerance.
bool Uniform(const dvec3& s);
double Mean(const dvec3& s);

// A number of the scene's metadata (FBX GlobalSettings) by key; false when it has none.
bool MetaNumber(const aiScene& scene, const char* key, double& value);
// The skeleton's axes and unit from GlobalSettings, with a warning for values that are no axis or length.
AxisConvention ReadAxes(const aiScene& scene, const std::string& where, std::vector<std::string>& warnings);

// One part of a model's local transform: an FBX transform component that assimp gave its own helper node
// ("Translation", "PreRotation", "RotationPivot", ...), or the real node's own matrix (kind "").
struct Part {
  std::string kind;
  dmat4 matrix{1.0};
};

inline bool IsRotationKind(std::string_view kind) {
  return kind == "Rotation" || kind == "PreRotation" || kind == "PostRotation";
}

// One FBX model (node), with the helper nodes assimp put above it folded in.
struct Model {
  std::string name;
  const aiNode* node = nullptr;
  int parent = -1;           // the enclosing model; -1 for assimp's root node
  std::vector<Part> parts;   // outermost first; their product is the model's local transform
  dmat4 local{1.0};
  dmat4 world{1.0};          // node pose
  std::vector<int> children;
};

// The channels one take has for one model.
struct Binding {
  const aiNodeAnim* whole = nullptr;          // a channel named like the model: its whole local transform
  std::vector<const aiNodeAnim*> parts;       // one per Part: a channel for that component, or null
  bool animated() const {
    return whole != nullptr || std::any_of(parts.begin(), parts.end(), [](const aiNodeAnim* c) { return c != nullptr; });
  }
};

// The keys one take has for one model (scene_take.cc).
struct ModelKeys;

class SceneReader {
 public:
  SceneReader(const aiScene& scene, std::string where) : scene_(scene), where_(std::move(where)) {}

  Result<CharacterFile> Read(const LoadOptions& options);

 private:
  Status CollectModels();
  Status ChooseJoints();
  Status ComputeRest();
  Result<Skeleton> BuildSkeleton();
  Result<Motion> SampleTake(const aiAnimation& take, const std::string& take_name);

  std::vector<int> ModelsNamed(const std::string& name) const;
  // The model a channel drives and the part it drives (-1: the whole local transform), or {-1, -1}.
  std::pair<int, int> ResolveChannel(const std::string& channel_name, bool prefer_joints) const;
  std::vector<Binding> Bind(const aiAnimation& take, std::vector<std::string>* unresolved) const;
  // Model `model`'s local transform at `ticks` from its keys.
  dmat4 Evaluate(int model, const ModelKeys& keys, double ticks) const;
  std::string Node(int model) const { return where_ + ": node " + QuotedName(models_[model].name); }

  const aiScene& scene_;
  std::string where_;
  std::vector<Model> models_;
  std::unordered_map<std::string, std::vector<int>> by_name_;
  std::vector<int> joints_;            // model indices, parents first
  std::vector<int> joint_of_;          // per model: its joint index or -1
  std::vector<bool> is_bone_;          // per model: a mesh skins to it
  std::vector<dmat4> bind_;            // per model: bind-pose world transform (valid for bones)
  std::vector<std::optional<int>> end_site_;  // per joint: the model that is its end site
  std::vector<dmat4> rest_world_;      // per joint: rest world transform (bind pose)
  std::vector<std::string> warnings_;
  AxisConvention axes_;
};

}  // namespace animera::fbx
