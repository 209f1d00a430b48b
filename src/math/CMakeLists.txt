# SPDX-License-Identifier: MIT
# Quaternions, Euler orders, axis conventions, slerp.
add_library(animera_math STATIC axes.cc euler.cc slerp.cc)
target_link_libraries(animera_math PUBLIC animera_base glm::glm)
