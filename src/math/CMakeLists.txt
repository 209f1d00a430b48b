# SPDX-License-Identifier: MIT
# Quaternions, Euler orders, axis conventions.
animera_library(math axes.cc euler.cc)
target_link_libraries(animera_math PUBLIC glm::glm)
