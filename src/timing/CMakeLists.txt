# SPDX-License-Identifier: MIT
# Delivery timing without sockets or threads: the source clock mapped onto the local one, a short pose
# history, interpolation, bounded extrapolation and prediction, One-Euro smoothing, delivery modes.
add_library(animera_timing STATIC clock_mapping.cc pose_history.cc rotation_motion.cc one_euro.cc delivery.cc)
target_link_libraries(animera_timing PUBLIC animera_math)
