// SPDX-License-Identifier: MIT
//
// Skeletons for tests that need real joint names but no file: the joints of the real captures 01_01.bvh
// and Boxing_Toes.bvh (name_families_test checks these lists against the files), and skeletons made of
// a naming family's names.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "rig/name_families.h"
#include "rig/skeleton.h"

namespace animera::test {

using NameAndParent = std::pair<std::string, std::string>;

extern const std::vector<NameAndParent> kCmu0101;
extern const std::vector<NameAndParent> kBoxingToes;

// A skeleton from names and parents with unit offsets; fails the calling test when it does not build.
Skeleton BuildNamed(const std::vector<NameAndParent>& joints, const std::string& name = "test");

// A skeleton made of the family's primary names with a plausible humanoid hierarchy (roles the family
// lacks are skipped); `roles` receives each joint's role.
Skeleton FamilySkeleton(const NameFamily& family, std::vector<Role>& roles);

}  // namespace animera::test
