# SPDX-License-Identifier: MIT
# Delivery timing without sockets or threads: the source clock mapped onto the local one, a short pose
# history, interpolation, bounded extrapolation and prediction, One-Euro smoothing, delivery modes, how
# early to wake before a clock deadline, SMPTE timecode.
animera_library(timing timecode.cc clock_mapping.cc pose_history.cc rotation_motion.cc one_euro.cc transit_floor.cc delivery.cc wake_margin.cc)
