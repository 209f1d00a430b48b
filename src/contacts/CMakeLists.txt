# SPDX-License-Identifier: MIT
# Contact-aware retargeting after the kernel: source foot contacts, two-bone IK, the per-output pass.
animera_library(contacts two_bone_ik.cc contact_detector.cc contact_rig.cc contacts_pass.cc contact_clip.cc)
