# SPDX-License-Identifier: MIT
# One precompiled header of the standard-library and GLM headers nearly every file includes, made once
# per build and reused by every library and program (animera_library calls animera_reuse_pch): parsing
# them is most of the compile time of a small file. They all compile with animera_flags and the build
# type's flags, so the header is valid for each; -Winvalid-pch (CMake adds it) makes a mismatch an error
# under ANIMERA_WERROR rather than a silent slow build. It holds no header of ours, so no library sees
# through it what its row does not use. GCC only: Clang refuses a header made under other macro
# definitions, and the libraries' definitions differ.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  file(WRITE ${PROJECT_BINARY_DIR}/pch_anchor.cc "// The translation unit animera_pch's precompiled header is made with.\n")
  add_library(animera_pch OBJECT ${PROJECT_BINARY_DIR}/pch_anchor.cc)
  target_link_libraries(animera_pch PRIVATE animera_flags glm::glm)
  set(ANIMERA_PCH_HEADERS <algorithm> <array> <cmath> <cstdint> <cstdio> <cstring> <functional> <map> <memory> <optional>
      <span> <string> <string_view> <unordered_map> <utility> <variant> <vector> <glm/gtc/quaternion.hpp> <glm/vec3.hpp>
      <glm/mat3x3.hpp>)
  target_precompile_headers(animera_pch PRIVATE ${ANIMERA_PCH_HEADERS})
endif()

# TARGET compiles with animera_pch's precompiled header (a no-op without one). Files built with other
# flags (a SIMD backend's -mavx2) opt out with the source property SKIP_PRECOMPILE_HEADERS.
function(animera_reuse_pch target)
  if(TARGET animera_pch)
    target_precompile_headers(${target} REUSE_FROM animera_pch)
  endif()
endfunction()
