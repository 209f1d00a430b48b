// SPDX-License-Identifier: MIT
#include "io/builtin_characters.h"

#include <string>
#include <vector>

#include "io/skeleton_file.h"
#include "rig/system_skeletons.h"
#include "rig/unity_humanoid.h"

namespace animera {

std::span<const EmbeddedFile> BuiltinCharacterFiles() {
  // FormatSkeletonFile writes every float so that it reads back exactly: the file is the skeleton.
  // The texts and names stay put once made: EmbeddedFile holds views of them.
  static const std::vector<std::string> texts = [] {
    std::vector<std::string> t{FormatSkeletonFile(UnityHumanoid())};
    for (const SystemSkeleton& s : SystemSkeletons()) t.push_back(FormatSkeletonFile(s.skeleton()));
    return t;
  }();
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n{"unity.skel"};
    for (const SystemSkeleton& s : SystemSkeletons()) n.push_back(std::string(s.name) + ".skel");
    return n;
  }();
  static const std::vector<EmbeddedFile> files = [] {
    std::vector<EmbeddedFile> all(EmbeddedFiles().begin(), EmbeddedFiles().end());
    for (size_t i = 0; i < texts.size(); ++i) all.push_back({names[i], texts[i]});
    return all;
  }();
  return files;
}

}  // namespace animera
