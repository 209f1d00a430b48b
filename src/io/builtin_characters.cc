// SPDX-License-Identifier: MIT
#include "io/builtin_characters.h"

#include <string>
#include <vector>

#include "io/skeleton_file.h"
#include "rig/unity_humanoid.h"

namespace animera {

std::span<const EmbeddedFile> BuiltinCharacterFiles() {
  // FormatSkeletonFile writes every float so that it reads back exactly: the file is the skeleton.
  static const std::string unity = FormatSkeletonFile(UnityHumanoid());
  static const std::vector<EmbeddedFile> files = [] {
    std::vector<EmbeddedFile> all(EmbeddedFiles().begin(), EmbeddedFiles().end());
    all.push_back({"unity.skel", unity});
    return all;
  }();
  return files;
}

}  // namespace animera
