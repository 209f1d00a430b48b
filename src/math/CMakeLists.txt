# SPDX-License-Identifier: MIT
# Quaternions, Euler orders, axis conventions, slerp, the shortest swing between directions.
animera_library(math axes.cc euler.cc slerp.cc swing.cc)
target_link_libraries(animera_math PUBLIC glm::glm)
