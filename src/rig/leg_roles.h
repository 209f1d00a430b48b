// SPDX-License-Identifier: MIT
//
// Leg roles read from the words legs are commonly named by, for skeletons no naming family covers
// (castle-game-engine's avatar: Leg1.L, Leg2.L, Foot.L; its knight: thigh_l, shin_l, foot_l, toes_l).
#pragma once

#include <vector>

#include "rig/role.h"
#include "rig/skeleton.h"

namespace animera {

// Fills in the leg roles `roles` (one per joint of `skeleton`) lacks. Per side, the chain is an upper
// leg (thigh, upleg, upperleg, leg1, femur), a lower leg below it (shin, calf, knee, lowerleg, leg2, leg,
// tibia), a foot below that (foot, ankle) and optionally toes below the foot (toe, toes, ball), names
// compared after NormalizeJointName with the side marker taken off; the first upper leg in skeleton
// order with a whole chain under it wins, so control bones beside the legs (knee poles, foot
// controls) are never taken. With both legs found, the nearest joint above both upper legs plays the
// hips if no joint does. A role is given only to a joint that plays none, and only if no joint plays it.
void AddLegRolesByName(const Skeleton& skeleton, std::vector<Role>& roles);

}  // namespace animera
