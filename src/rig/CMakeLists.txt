# SPDX-License-Identifier: MIT
# Skeletons and clips, naming families and joint maps, the retarget builder, a clip through a retarget,
# the Unity humanoid VMC speaks of, and the skeletons mocap systems stream (system_skeletons.h).
animera_library(rig skeleton.cc name_families.cc joint_name.cc joint_map.cc hierarchy_fit.cc leg_roles.cc retarget_builder.cc retarget_clip.cc unity_humanoid.cc
  system_skeletons.cc
  mocopi_skeleton.cc
  xsens_skeleton.cc
  axis_skeleton.cc
  natnet_skeleton.cc
  rokoko_skeleton.cc)
