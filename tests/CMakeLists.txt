# SPDX-License-Identifier: MIT
find_package(GTest REQUIRED)
include(GoogleTest)

# Real captures come from Debian's assimp-testmodels package (tools/setup.sh installs it).
set(ANIMERA_CAPTURE_DIR "/usr/share/assimp/models/BVH" CACHE PATH "Directory holding 01_01.bvh, 01_03.bvh, Boxing_Toes.bvh")

# Shared test code: the world-space oracle, random rigs, paths to test data.
add_library(animera_test_support STATIC test_support.cc oracle.cc random_rig.cc test_skeletons.cc)
target_link_libraries(animera_test_support PUBLIC animera_core GTest::gtest)
target_compile_definitions(animera_test_support PUBLIC
  ANIMERA_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  ANIMERA_RIGS_DIR="${PROJECT_SOURCE_DIR}/src/server/rigs"
  ANIMERA_CAPTURE_DIR="${ANIMERA_CAPTURE_DIR}")

# One executable per feature, so a feature's tests build and run on their own.
function(animera_test name)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE animera_test_support GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT 900)
endfunction()

foreach(t
    conventions_test seed_example_test axes_test euler_test skeleton_test
    bvh_test skeleton_file_test name_families_test joint_map_test
    rig_builder_test oracle_test kernel_isa_test captures_test seed_rigs_test offline_test)
  animera_test(${t})
endforeach()

# The command line is tested as a user runs it, including the cases that must fail.
add_test(NAME cli.retarget_csv
  COMMAND animera retarget --source ${ANIMERA_CAPTURE_DIR}/01_01.bvh
          --target ${ANIMERA_CAPTURE_DIR}/Boxing_Toes.bvh --out ${CMAKE_CURRENT_BINARY_DIR}/cli_retarget.csv)
add_test(NAME cli.inspect_pair
  COMMAND animera inspect ${ANIMERA_CAPTURE_DIR}/01_01.bvh ${ANIMERA_CAPTURE_DIR}/Boxing_Toes.bvh)
add_test(NAME cli.bench_kernel_smoke COMMAND animera bench kernel --joints 20 --quick)
add_test(NAME cli.rejects_missing_file COMMAND animera inspect ${CMAKE_CURRENT_BINARY_DIR}/no_such_file.bvh)
set_tests_properties(cli.rejects_missing_file PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.rejects_unknown_command COMMAND animera frobnicate)
set_tests_properties(cli.rejects_unknown_command PROPERTIES WILL_FAIL TRUE)

animera_test(wire_test)
target_link_libraries(wire_test PRIVATE animera_wire)

animera_test(sequence_test)
target_link_libraries(sequence_test PRIVATE animera_wire)

# UDP sockets over real loopback sockets.
animera_test(udp_socket_test)
target_link_libraries(udp_socket_test PRIVATE animera_net)

# The server engine without sockets.
animera_test(engine_test)
target_link_libraries(engine_test PRIVATE animera_server_logic)

# The frame path's allocations, counted by a replacement global allocator.
animera_test(allocation_test)
target_link_libraries(allocation_test PRIVATE animera_server_logic)

# The client library: lossy and UDP transports, the sender, and the subscriber against a fake server.
foreach(t client_transport_test client_subscriber_test)
  animera_test(${t})
  target_link_libraries(${t} PRIVATE animera_client)
endforeach()

# The server over real loopback sockets, with the client library.
animera_test(server_e2e_test)
target_link_libraries(server_e2e_test PRIVATE animera_server animera_client)

# The server as a process: signals, reloads, the embedded default.
add_test(NAME cli.serve_signals COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/serve_signals_test.sh $<TARGET_FILE:animera>)
add_test(NAME cli.serve_embedded_default_runs
  COMMAND animera serve --duration 0.3 --ingress 127.0.0.1:0 --subscribers 127.0.0.1:0 --no-display)
add_test(NAME cli.serve_rejects_bad_config COMMAND animera serve --config ${CMAKE_CURRENT_SOURCE_DIR}/data/formats/humanoid.skel)
set_tests_properties(cli.serve_rejects_bad_config PROPERTIES WILL_FAIL TRUE)

# The running server's allocations, per thread.
animera_test(server_allocation_test)
target_link_libraries(server_allocation_test PRIVATE animera_server animera_client)
# GCC inlines the replacement operator delete and then mistakes its free() for a mismatch with new.
target_compile_options(server_allocation_test PRIVATE -Wno-mismatched-new-delete)
target_compile_options(allocation_test PRIVATE -Wno-mismatched-new-delete)
