# SPDX-License-Identifier: MIT
# libFuzzer targets, one per parser, each a ctest `fuzz.NAME` that replays its seeds and fuzzes for
# ANIMERA_FUZZ_SECONDS (docs/fuzzing.md). Configure a build of its own with Clang:
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -DANIMERA_FUZZ=ON -DANIMERA_BENCHMARKS=OFF
include(${PROJECT_SOURCE_DIR}/cmake/fuzzing.cmake)

# What the targets and the seed generator share: the engine driven without sockets, the primed engines.
add_library(animera_fuzz_support STATIC engine_driver.cc fixtures.cc)
target_include_directories(animera_fuzz_support PUBLIC ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(animera_fuzz_support PUBLIC animera_server animera_protocols_native animera_protocols_vmc)

animera_fuzz_target(native SOURCES native_fuzz.cc LIBS animera_fuzz_support DICT dict/native.dict)
animera_fuzz_target(vmc SOURCES vmc_fuzz.cc LIBS animera_fuzz_support DICT dict/vmc.dict)
animera_fuzz_target(bvh SOURCES bvh_fuzz.cc LIBS animera_io DICT dict/bvh.dict ARGS -max_len=16384)
animera_fuzz_target(skel SOURCES skel_fuzz.cc LIBS animera_io DICT dict/skel.dict ARGS -max_len=16384)
animera_fuzz_target(server_config SOURCES server_config_fuzz.cc file_guard.cc LIBS animera_server DICT dict/server_config.dict
  ARGS -max_len=16384)
animera_fuzz_target(joint_map SOURCES joint_map_fuzz.cc LIBS animera_fuzz_support DICT dict/joint_map.dict
  ARGS -max_len=16384)
animera_fuzz_target(recording SOURCES recording_fuzz.cc LIBS animera_tools DICT dict/recording.dict
  ARGS -max_len=65536)
animera_fuzz_target(character SOURCES character_fuzz.cc file_guard.cc LIBS animera_io DICT dict/character.dict ARGS -max_len=65536)
animera_fuzz_target(fbx SOURCES fbx_fuzz.cc file_guard.cc LIBS animera_io DICT dict/fbx.dict ARGS -max_len=131072)
# The mocap systems' decoders, each through the same harness: primed by the system's emulator.
set(animera_fuzz_systems mocopi xsens axis natnet rokoko)
foreach(system ${animera_fuzz_systems})
  set(dict)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dict/${system}.dict)
    set(dict DICT dict/${system}.dict)
  endif()
  animera_fuzz_target(${system} SOURCES source_fuzz.cc LIBS animera_fuzz_support animera_emulators ${dict} ARGS -max_len=65507)
  target_compile_definitions(fuzz_${system} PRIVATE ANIMERA_FUZZ_SYSTEM="${system}")
endforeach()

# The seed corpora, rebuilt whenever the generator, the script or a file they read changes: made by
# make_seeds (protocol datagrams, recordings, maps: things built with the project's own writers) and
# make_seeds.py (the real files, copied, trimmed or repacked).
set(ANIMERA_FUZZ_VRM_AVATAR "/usr/share/doc/castle-game-engine-doc/examples/fps_game/data/avatar/avatar.gltf"
    CACHE FILEPATH "castle-game-engine-doc's fps_game avatar, made into VRM seeds by tools/make_test_vrm.py")
set(ANIMERA_GLTF_AVATAR_DIR
    "/usr/share/doc/castle-game-engine-doc/examples/animations/expose_transformations_to_animate_children/data/humanoid"
    CACHE PATH "Directory of castle-game-engine-doc's humanoid.gltf and humanoid.bin (a glTF seed)")
add_executable(animera_make_seeds make_seeds.cc)
target_link_libraries(animera_make_seeds PRIVATE animera_fuzz_support animera_tools animera_emulators)
file(GLOB_RECURSE seed_inputs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/io/characters/* ${PROJECT_SOURCE_DIR}/tests/data/*)
set(seeds ${CMAKE_CURRENT_BINARY_DIR}/seeds)
add_custom_command(
  OUTPUT ${seeds}/.stamp
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${seeds}
  COMMAND animera_make_seeds ${seeds} ${ANIMERA_CAPTURE_DIR}/01_01.bvh
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/make_seeds.py --out ${seeds} --source ${PROJECT_SOURCE_DIR}
          --captures ${ANIMERA_CAPTURE_DIR} --gltf-models /usr/share/assimp/models/glTF2 --avatar ${ANIMERA_GLTF_AVATAR_DIR}
          --vrm-avatar ${ANIMERA_FUZZ_VRM_AVATAR}
  COMMAND ${CMAKE_COMMAND} -E touch ${seeds}/.stamp
  DEPENDS animera_make_seeds ${CMAKE_CURRENT_SOURCE_DIR}/make_seeds.py ${PROJECT_SOURCE_DIR}/docs/server.md ${seed_inputs}
  COMMENT "writing the fuzz seed corpora"
  VERBATIM)
add_custom_target(animera_fuzz_seeds ALL DEPENDS ${seeds}/.stamp)

# Everything `tools/dev.sh fuzz` needs: the fuzzers and their seeds.
list(TRANSFORM animera_fuzz_systems PREPEND fuzz_ OUTPUT_VARIABLE animera_fuzz_system_targets)
add_custom_target(animera_fuzz DEPENDS animera_fuzz_seeds fuzz_native fuzz_vmc fuzz_bvh fuzz_skel fuzz_server_config
  fuzz_joint_map fuzz_recording fuzz_character fuzz_fbx ${animera_fuzz_system_targets})
