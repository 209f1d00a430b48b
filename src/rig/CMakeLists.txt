# SPDX-License-Identifier: MIT
# Skeletons and clips, naming families and joint maps, the retarget builder, a clip through a retarget.
add_library(animera_rig STATIC skeleton.cc name_families.cc joint_map.cc retarget_builder.cc retarget_clip.cc)
target_link_libraries(animera_rig PUBLIC animera_kernel)
