# SPDX-License-Identifier: MIT
# Quaternions, Euler orders, axis conventions, slerp.
animera_library(math axes.cc euler.cc slerp.cc)
target_link_libraries(animera_math PUBLIC glm::glm)
