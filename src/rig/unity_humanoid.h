// SPDX-License-Identifier: MIT
//
// Unity's humanoid, the skeleton VMC speaks of: the 55 HumanBodyBones, with Unity's names and humanoid
// hierarchy (eyes, jaw, three joints per finger), in VRM's normalised T-pose. Every rest rotation is
// identity, as VMC's bone rotations assume; arms and fingers straight out along X with the palms down,
// thumbs level at 45 degrees forward, legs straight down, feet along +Z. Unity space (kUnityAxes):
// left-handed, Y up, facing +Z, so the character's left side is -X; metres. An adult 1.72 m tall, the
// Hips at 0.96, the toe tips on y = 0, mirror-symmetric about x = 0. It is the built-in character
// "unity" (io/formats.h) and the skeleton of VMC's bone names (protocols/vmc/humanoid.h).
#pragma once

#include "rig/skeleton.h"

namespace animera {

// Built once, on first use (thread-safe). Joints parents first: the spine to the head, the eyes and the
// jaw, the left arm with its fingers (thumb, index, middle, ring, little), the right arm, the left leg,
// the right leg. The skeleton is named "Unity".
const Skeleton& UnityHumanoid();

}  // namespace animera
