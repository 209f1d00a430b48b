# SPDX-License-Identifier: MIT
# Character file formats behind one registry (formats.h: BVH, .skel, glTF/VRM, FBX), CSV output, and the
# built-in characters, compiled in from characters/ (and "unity" from rig/unity_humanoid.h) so that every
# command knows them by name with no file at hand.
set(builtin_characters ${CMAKE_CURRENT_SOURCE_DIR}/characters/humanik.skel ${CMAKE_CURRENT_SOURCE_DIR}/characters/ipi.bvh
    ${CMAKE_CURRENT_SOURCE_DIR}/characters/cmu.bvh)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/embedded_characters.cc
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/embedded_characters.cc "-DFILES=${builtin_characters}"
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  DEPENDS ${builtin_characters} ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  COMMENT "embedding built-in characters"
  VERBATIM)
# glTF and VRM through Debian's TinyGLTF, the JSON the glTF writer edits through nlohmann-json, FBX (and the
# other formats assimp reads) through its assimp, measured first (fbx_budget.h; zlib for its compressed curves). Keys of both are sampled by one module, key_sampling.cc.
find_package(TinyGLTF REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(assimp REQUIRED)
find_package(ZLIB REQUIRED)
animera_library(io bvh.cc bvh_channels.cc bvh_writer.cc skeleton_file.cc csv.cc key_sampling.cc glb.cc
  gltf.cc gltf_accessors.cc gltf_nodes.cc gltf_skin.cc gltf_vrm.cc json_depth.cc
  gltf_writer.cc gltf_tracks.cc gltf_json.cc scene.cc scene_settings.cc scene_take.cc fbx_budget.cc formats.cc builtin_characters.cc
  ${CMAKE_CURRENT_BINARY_DIR}/embedded_characters.cc)
target_link_libraries(animera_io PRIVATE TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json assimp::assimp ZLIB::ZLIB)
