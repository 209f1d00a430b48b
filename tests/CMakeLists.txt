# SPDX-License-Identifier: MIT
find_package(GTest REQUIRED)
include(GoogleTest)

# Real captures come from Debian's assimp-testmodels package (tools/setup.sh installs it).
set(ANIMERA_CAPTURE_DIR "/usr/share/assimp/models/BVH" CACHE PATH "Directory holding 01_01.bvh, 01_03.bvh, Boxing_Toes.bvh")

# The tests' own code is compiled without optimisation: what they test is the libraries', built as the
# build type says, and GoogleTest's macros take twice as long to compile at -O3 for no gain. The shared
# test code, whose world-space oracle turns millions of rotations, keeps -O2. Every test reuses one
# precompiled header of GoogleTest and the libraries' common headers (cmake/pch.cmake), made once with
# the tests' flags.
add_compile_options(-O0)

# Shared test code: the world-space oracle, random rigs, paths to test data.
add_library(animera_test_support STATIC test_support.cc oracle.cc random_rig.cc test_skeletons.cc python_peer.cc)
target_link_libraries(animera_test_support PUBLIC animera_io GTest::gtest)
target_compile_options(animera_test_support PRIVATE -O2)
target_compile_definitions(animera_test_support PUBLIC
  ANIMERA_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  ANIMERA_CHARACTERS_DIR="${PROJECT_SOURCE_DIR}/src/io/characters"
  ANIMERA_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  ANIMERA_CAPTURE_DIR="${ANIMERA_CAPTURE_DIR}")
if(TARGET animera_pch)  # GCC (cmake/pch.cmake)
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/test_pch_anchor.cc "// The translation unit the tests' precompiled header is made with.\n")
  add_library(animera_test_pch OBJECT ${CMAKE_CURRENT_BINARY_DIR}/test_pch_anchor.cc)
  target_link_libraries(animera_test_pch PRIVATE animera_test_support)
  target_precompile_headers(animera_test_pch PRIVATE <gtest/gtest.h> ${ANIMERA_PCH_HEADERS})
endif()

# One executable per feature, so a feature's tests build and run on their own.
function(animera_test name)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE animera_test_support GTest::gtest_main)
  if(TARGET animera_pch)
    target_precompile_headers(${name} REUSE_FROM animera_test_pch)
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT 900)
endfunction()

# The retarget's math, each against the oracle: characters, maps, builds, the kernel, real captures.
set(animera_math_tests
    quoted_test conventions_test seed_example_test axes_test euler_test skeleton_test
    bvh_test skeleton_file_test formats_test name_families_test joint_map_test
    retarget_builder_test oracle_test kernel_isa_test captures_test seed_rigs_test offline_test
    slerp_test key_sampling_test auto_map_test)
foreach(t ${animera_math_tests})
  animera_test(${t})
endforeach()
target_sources(bvh_test PRIVATE bvh_bad_input_test.cc)
add_custom_target(animera_math_tests DEPENDS ${animera_math_tests})
# The scalar-reference build runs these with the kernel's portable backend. The rest of the suite
# (protocols, server, tools) does not depend on which backend turns the rotations, and runs in the
# SIMD build; `tools/dev.sh test` builds only `animera_math_tests` in the scalar one.
if(ANIMERA_SCALAR_REFERENCE)
  return()
endif()

# Contact-aware retargeting: the two-bone IK against a numerical oracle, contacts on captures, leg roles
# found by their words (castle's avatar and knight), and the engine's output with contacts against the
# offline retarget.
foreach(t two_bone_ik_test contacts_test leg_roles_test)
  animera_test(${t})
  target_link_libraries(${t} PRIVATE animera_contacts)
endforeach()

# The command line is tested as a user runs it, including the cases that must fail.
add_test(NAME cli.retarget_csv
  COMMAND animera retarget --source ${ANIMERA_CAPTURE_DIR}/01_01.bvh
          --target ${ANIMERA_CAPTURE_DIR}/Boxing_Toes.bvh --out ${CMAKE_CURRENT_BINARY_DIR}/cli_retarget.csv)
add_test(NAME cli.retarget_contacts
  COMMAND animera retarget --source ${ANIMERA_CAPTURE_DIR}/01_01.bvh --target humanik --contacts on
          --out ${CMAKE_CURRENT_BINARY_DIR}/cli_retarget_contacts.csv)
set_tests_properties(cli.retarget_contacts PROPERTIES PASS_REGULAR_EXPRESSION "legs' length ratio unless given\\), contacts on.*wrote"
  FAIL_REGULAR_EXPRESSION "animera: error")
add_test(NAME cli.bench_contacts_smoke COMMAND animera bench contacts --quick)
set_tests_properties(cli.bench_contacts_smoke PROPERTIES
  PASS_REGULAR_EXPRESSION "\"bench\":\"contacts\".*\"skate_cm\":\\{\"p50\":[0-9]"
  FAIL_REGULAR_EXPRESSION "animera: error")
add_test(NAME cli.inspect_pair
  COMMAND animera inspect ${ANIMERA_CAPTURE_DIR}/01_01.bvh ${ANIMERA_CAPTURE_DIR}/Boxing_Toes.bvh)
add_test(NAME cli.bench_kernel_smoke COMMAND animera bench kernel --joints 20 --quick)
# The network benchmarks as smoke runs: they start, measure both paths and print their JSON. Their
# figures are not judged here (timing on a shared machine); run alone, as they pin threads to cores.
# A timed figure that was measured: a positive decimal (a server stage may take under 1 us).
set(kPositive "([0-9]*[1-9][0-9]*\\.[0-9]+|[0-9]+\\.[0-9]*[1-9][0-9]*)")
add_test(NAME cli.bench_latency_smoke COMMAND animera bench latency --seconds 1 --rate 500)
add_test(NAME cli.bench_throughput_smoke COMMAND animera bench throughput --quick)
# With a viewer and its page on a second server: both servers answered and the page was sent frames.
add_test(NAME cli.bench_latency_viewer_smoke COMMAND animera bench latency --viewer --seconds 1 --rate 300)
set_tests_properties(cli.bench_latency_viewer_smoke PROPERTIES RUN_SERIAL TRUE
  PASS_REGULAR_EXPRESSION "\"with_viewer\":\\{\"p50\":${kPositive}.*\"viewer\":\\{\"ticks\":[1-9][0-9]*,\"frames_sent\":[1-9]"
  FAIL_REGULAR_EXPRESSION "runtime error|Sanitizer|animera: error")
# The same with a real page: headless Chromium drawing four skinned glTF characters while the bench
# measures (bench/latency_viewer_page.py, one short run); skipped when Chromium or the avatar is absent.
add_test(NAME cli.bench_latency_viewer_page_smoke
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/bench/latency_viewer_page.py $<TARGET_FILE:animera> --runs 1 --seconds 1)
set_tests_properties(cli.bench_latency_viewer_page_smoke PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE TIMEOUT 300
  PASS_REGULAR_EXPRESSION "page: 4 meshes drawn.*medians of the runs"
  FAIL_REGULAR_EXPRESSION "FAIL|Traceback|runtime error|Sanitizer|animera: error")
add_test(NAME cli.bench_latency_vmc_smoke COMMAND animera bench latency --vmc --seconds 1 --rate 500)
set_tests_properties(cli.bench_latency_vmc_smoke PROPERTIES RUN_SERIAL TRUE
  PASS_REGULAR_EXPRESSION "\"output\":\"vmc\".*\"server\":\\{\"p50\":${kPositive}"
  FAIL_REGULAR_EXPRESSION "runtime error|Sanitizer|animera: error")
# Contacts on beside off: both servers answered, and the server stage with contacts on was timed.
add_test(NAME cli.bench_latency_contacts_smoke COMMAND animera bench latency --contacts --seconds 1 --rate 500)
set_tests_properties(cli.bench_latency_contacts_smoke PROPERTIES RUN_SERIAL TRUE
  PASS_REGULAR_EXPRESSION "\"server\":\\{\"p50\":${kPositive}.*\"with_contacts_stage\":\\{\"p50\":${kPositive}.*\"contacts\":\\{\"frames\":[1-9]"
  FAIL_REGULAR_EXPRESSION "runtime error|Sanitizer|animera: error")
# The DDS output beside the native subscription: samples came back through a DdsReader, none lost.
add_test(NAME cli.bench_latency_dds_smoke COMMAND animera bench latency --dds --seconds 1 --rate 300)
set_tests_properties(cli.bench_latency_dds_smoke PROPERTIES RUN_SERIAL TRUE
  ENVIRONMENT "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/bench/cyclonedds_loopback.xml"
  PASS_REGULAR_EXPRESSION "\"dds\":\\{\"round_trip\":\\{\"p50\":${kPositive}.*\"lost\":0\\}"
  FAIL_REGULAR_EXPRESSION "runtime error|Sanitizer|animera: error")
# A mocap system as a source: its server answered with TargetFrames, whose server stage was timed.
add_test(NAME cli.bench_latency_source_smoke COMMAND animera bench latency --source mocopi --seconds 1 --rate 500)
set_tests_properties(cli.bench_latency_source_smoke PROPERTIES RUN_SERIAL TRUE
  PASS_REGULAR_EXPRESSION "\"sources\":\\[\\{\"system\":\"mocopi\",\"stream\":\"mocopi:[^\"]+\".*\"stages\":\\{\"network_in\":\\{[^}]*\\},\"server\":\\{\"p50\":${kPositive}"
  FAIL_REGULAR_EXPRESSION "runtime error|Sanitizer|animera: error")
# Xsens MVN in, from its emulator: one quaternion pose datagram a frame, the stream named by the meta data.
add_test(NAME cli.bench_latency_source_xsens_smoke COMMAND animera bench latency --source xsens --seconds 1 --rate 500)
set_tests_properties(cli.bench_latency_source_xsens_smoke PROPERTIES RUN_SERIAL TRUE
  PASS_REGULAR_EXPRESSION "\"sources\":\\[\\{\"system\":\"xsens\",\"stream\":\"xsens:Actor\".*\"datagrams\":1,.*\"stages\":\\{\"network_in\":\\{[^}]*\\},\"server\":\\{\"p50\":${kPositive}"
  FAIL_REGULAR_EXPRESSION "runtime error|Sanitizer|animera: error")
# Axis Neuron in, from its emulator: one binary BVH frame a datagram, the stream named by the avatar.
add_test(NAME cli.bench_latency_source_axis_smoke COMMAND animera bench latency --source axis --seconds 1 --rate 500)
set_tests_properties(cli.bench_latency_source_axis_smoke PROPERTIES RUN_SERIAL TRUE
  PASS_REGULAR_EXPRESSION "\"sources\":\\[\\{\"system\":\"axis\",\"stream\":\"axis:Actor\".*\"datagrams\":1,.*\"stages\":\\{\"network_in\":\\{[^}]*\\},\"server\":\\{\"p50\":${kPositive}"
  FAIL_REGULAR_EXPRESSION "runtime error|Sanitizer|animera: error")
# VMC in, from the benchmark's VMC performer (four bundles a frame).
add_test(NAME cli.bench_latency_source_vmc_smoke COMMAND animera bench latency --source vmc --seconds 1 --rate 500)
set_tests_properties(cli.bench_latency_source_vmc_smoke PROPERTIES RUN_SERIAL TRUE
  PASS_REGULAR_EXPRESSION "\"sources\":\\[\\{\"system\":\"vmc\",\"stream\":\"vmc:[^\"]+\".*\"datagrams\":4,.*\"stages\":\\{\"network_in\":\\{[^}]*\\},\"server\":\\{\"p50\":${kPositive}"
  FAIL_REGULAR_EXPRESSION "runtime error|Sanitizer|animera: error")
set_tests_properties(cli.bench_latency_smoke PROPERTIES RUN_SERIAL TRUE
  PASS_REGULAR_EXPRESSION "\"server\":\\{\"p50\":${kPositive}.*\"raw\":\\{\"p50\":${kPositive}.*\"ratio\":\\{\"p50\"")
set_tests_properties(cli.bench_throughput_smoke PROPERTIES RUN_SERIAL TRUE
  PASS_REGULAR_EXPRESSION "\"sustained_fps\":[1-9].*\"ratios\":\\[\\{\"subscribers\":1,\"identical\":false,\"server_over_raw\":(0\\.0*[1-9]|[1-9]).*\"peak_rss\":\\{\"streams\":16,\"subscribers\":16,\"bytes\":[1-9]")
# A pass pattern makes ctest ignore the exit code; a sanitizer report or an error still fails the run.
set_tests_properties(cli.bench_latency_smoke cli.bench_throughput_smoke PROPERTIES
  FAIL_REGULAR_EXPRESSION "runtime error|Sanitizer|animera: error")
add_test(NAME cli.rejects_missing_file COMMAND animera inspect ${CMAKE_CURRENT_BINARY_DIR}/no_such_file.bvh)
set_tests_properties(cli.rejects_missing_file PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.exit_codes COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/exit_codes_test.sh $<TARGET_FILE:animera>)
add_test(NAME cli.realtime_refused COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/realtime_refused_test.sh $<TARGET_FILE:animera>)
add_test(NAME cli.realtime_default COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/realtime_default_test.sh $<TARGET_FILE:animera>)
add_test(NAME cli.rejects_unknown_command COMMAND animera frobnicate)
set_tests_properties(cli.rejects_unknown_command PROPERTIES WILL_FAIL TRUE)

animera_test(native_messages_test)
target_sources(native_messages_test PRIVATE native_inspect_test.cc native_checks_test.cc)
target_link_libraries(native_messages_test PRIVATE animera_protocols_native)

# OSC 1.0, checked against liblo (Debian's python3-liblo, an implementation we did not write).
animera_test(osc_test)
target_sources(osc_test PRIVATE osc_malformed_test.cc osc_writer_test.cc osc_liblo_test.cc)
target_link_libraries(osc_test PRIVATE animera_protocols_osc)

# VMC out and in without sockets.
animera_test(mocopi_test)
target_link_libraries(mocopi_test PRIVATE animera_protocols_mocopi animera_emulators animera_test_allocations)
animera_test(xsens_test)
target_sources(xsens_test PRIVATE xsens_drops_test.cc xsens_streams_test.cc)
target_link_libraries(xsens_test PRIVATE animera_protocols_xsens animera_protocols_registry animera_emulators animera_test_allocations)
animera_test(axis_test)
target_sources(axis_test PRIVATE axis_datagrams_test.cc axis_streams_test.cc)
target_link_libraries(axis_test PRIVATE animera_server animera_protocols_axis animera_emulators animera_test_allocations)
animera_test(natnet_test)
target_sources(natnet_test PRIVATE natnet_drops_test.cc natnet_streams_test.cc)
target_link_libraries(natnet_test PRIVATE animera_protocols_natnet animera_emulators animera_server animera_test_allocations)
# Rokoko Studio: frames by hand and from the emulator; liblz4 writes the test's own LZ4 frames.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
animera_test(rokoko_test)
target_sources(rokoko_test PRIVATE rokoko_drops_test.cc rokoko_streams_test.cc)
target_link_libraries(rokoko_test PRIVATE animera_protocols_rokoko animera_protocols_registry animera_emulators
  animera_test_allocations PkgConfig::LZ4)
animera_test(vmc_test)
target_sources(vmc_test PRIVATE vmc_decoder_test.cc vmc_engine_test.cc)
target_link_libraries(vmc_test PRIVATE animera_server animera_protocols_native animera_protocols_vmc)

# The built-in characters.
animera_test(unity_character_test)
# The VRM test characters are made at build time from castle-game-engine-doc's avatar (GPL-2+/LGPL-2+,
# so derived files stay out of the repository): tools/make_test_vrm.py, standard-library python3.
set(ANIMERA_AVATAR_GLTF "/usr/share/doc/castle-game-engine-doc/examples/fps_game/data/avatar/avatar.gltf" CACHE FILEPATH
    "castle-game-engine-doc's fps_game avatar, from which the VRM test characters are made")
set(vrm_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_custom_command(OUTPUT ${vrm_dir}/avatar_vrm0.vrm ${vrm_dir}/avatar_vrm1.vrm
  COMMAND python3 ${PROJECT_SOURCE_DIR}/tools/make_test_vrm.py ${ANIMERA_AVATAR_GLTF} ${vrm_dir}
  DEPENDS ${PROJECT_SOURCE_DIR}/tools/make_test_vrm.py ${ANIMERA_AVATAR_GLTF}
  COMMENT "Making the VRM test characters")
add_custom_target(animera_test_vrm DEPENDS ${vrm_dir}/avatar_vrm0.vrm ${vrm_dir}/avatar_vrm1.vrm)
animera_test(gltf_test)
target_sources(gltf_test PRIVATE gltf_synthetic_test.cc gltf_vrm_test.cc gltf_retarget_test.cc gltf_broken_test.cc)
add_dependencies(gltf_test animera_test_vrm)
target_compile_definitions(gltf_test PRIVATE ANIMERA_GENERATED_DIR="${vrm_dir}" ANIMERA_AVATAR_GLTF="${ANIMERA_AVATAR_GLTF}")
animera_test(fbx_test)
target_sources(fbx_test PRIVATE fbx_pivots_test.cc fbx_blender_test.cc)
# fbx_test reads the files again with assimp itself, to check the loader against assimp's own keys and glTF importer.
find_package(assimp REQUIRED)
target_link_libraries(fbx_test PRIVATE assimp::assimp)

# Every include in src/, bench/ and tests/ is one cmake/architecture.cmake allows; and the check itself
# rejects each kind of wrong include, written into a scratch tree, naming the file (tests/layering).
add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake)
add_test(NAME layering.rejects_wrong_includes
  COMMAND ${CMAKE_COMMAND} -DCHECKER=${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake
          -DSCRATCH=${CMAKE_CURRENT_BINARY_DIR}/layering -P ${CMAKE_CURRENT_SOURCE_DIR}/layering/layering_test.cmake)

# The walls are the compiler's (cmake/walls.cmake): a library's include path holds no folder its row does
# not use, so each of these includes fails to compile against it, while a folder it uses compiles. Each
# probe is built on demand, outside `all`, one at a time.
function(animera_wall_probe name library header)
  set(source ${CMAKE_CURRENT_BINARY_DIR}/walls/${name}.cc)
  file(CONFIGURE OUTPUT ${source} CONTENT "#include \"${header}\"\n")
  add_library(wall_${name} OBJECT EXCLUDE_FROM_ALL ${source})
  target_link_libraries(wall_${name} PRIVATE ${library})
  add_test(NAME walls.${name} COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target wall_${name})
  set_tests_properties(walls.${name} PROPERTIES RESOURCE_LOCK animera_build_tree)
  if(ARGN STREQUAL "FAILS")
    string(REPLACE "." "\\." pattern "${header}")
    set_tests_properties(walls.${name} PROPERTIES
      PASS_REGULAR_EXPRESSION "${pattern}: No such file or directory|'${pattern}' file not found")
  endif()
endfunction()
animera_wall_probe(vmc_sees_rig animera_protocols_vmc rig/unity_humanoid.h)
animera_wall_probe(vmc_sees_no_io animera_protocols_vmc io/formats.h FAILS)
animera_wall_probe(client_sees_no_io animera_client io/formats.h FAILS)
animera_wall_probe(engine_sees_no_native animera_engine protocols/native/messages.h FAILS)

# What an engine plugin embeds: a program that links the client library alone links, and its link line
# (the linker's map) holds no character file format: no animera_io, assimp, TinyGLTF, draco or minizip.
add_executable(client_only client_only.cc)
target_link_libraries(client_only PRIVATE animera_client)
target_link_options(client_only PRIVATE "LINKER:-Map=${CMAKE_CURRENT_BINARY_DIR}/client_only.map")
add_test(NAME client.link_closure
  COMMAND ${CMAKE_COMMAND} -DMAP=${CMAKE_CURRENT_BINARY_DIR}/client_only.map -P ${CMAKE_CURRENT_SOURCE_DIR}/client_closure.cmake)
add_test(NAME client.only_runs COMMAND client_only)

animera_test(sequence_test)
target_link_libraries(sequence_test PRIVATE animera_protocols)

# UDP sockets over real loopback sockets.
animera_test(udp_socket_test)
target_link_libraries(udp_socket_test PRIVATE animera_net)

# The server's configuration file.
animera_test(server_config_test)
target_link_libraries(server_config_test PRIVATE animera_server)
target_compile_definitions(server_config_test PRIVATE ANIMERA_AVATAR_GLTF="${ANIMERA_AVATAR_GLTF}")

# The server engine without sockets (engine_harness.h), one program of four files by subject.
animera_test(engine_test)
target_sources(engine_test PRIVATE engine_delivery_test.cc engine_limits_test.cc engine_admission_test.cc)
target_link_libraries(engine_test PRIVATE animera_server animera_protocols_native)

# The sequence lock, and the pose board's tracks on it, under concurrent readers.
animera_test(seqlock_test)
animera_test(pose_board_test)
target_link_libraries(pose_board_test PRIVATE animera_engine)

# The frame path's allocations, counted by a replacement global allocator.
animera_test(allocation_test)
target_link_libraries(allocation_test PRIVATE animera_server animera_protocols_native animera_protocols_vmc)

# The client library: lossy and UDP transports, the sender, and the subscriber against a fake server.
foreach(t client_transport_test client_subscriber_test client_session_test)
  animera_test(${t})
  target_link_libraries(${t} PRIVATE animera_client)
endforeach()
target_sources(client_subscriber_test PRIVATE client_subscriber_frames_test.cc client_subscriber_sampler_test.cc)

# The server over real loopback sockets, with the client library.
add_library(animera_test_loopback STATIC loopback.cc)
target_link_libraries(animera_test_loopback PUBLIC animera_server animera_net GTest::gtest)
animera_test(server_e2e_test)
target_sources(server_e2e_test PRIVATE server_e2e_destinations_test.cc server_e2e_sockets_test.cc)
target_link_libraries(server_e2e_test PRIVATE animera_test_loopback animera_client)
# The NatNet listener as a client of Motive, and on a multicast group.
animera_test(natnet_server_test)
target_link_libraries(natnet_server_test PRIVATE animera_test_loopback animera_emulators)
animera_test(shared_key_test)
target_link_libraries(shared_key_test PRIVATE animera_test_loopback animera_client)
# Multicast destinations: the engine's in-band descriptions, and receivers joining a group over loopback.
animera_test(multicast_test)
target_link_libraries(multicast_test PRIVATE animera_test_loopback animera_client animera_protocols_native animera_test_allocations)
# On real network stacks: a server and two render nodes in network namespaces (tests/netns/netns.sh),
# as root; skipped, saying why, elsewhere.
foreach(group 239.255.77.1:47950 [ff15::77]:47950)
  string(FIND "${group}" "[" v6)
  set(name netns.multicast_ipv4)
  if(v6 EQUAL 0)
    set(name netns.multicast_ipv6)
  endif()
  add_test(NAME ${name} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/netns/multicast_test.sh $<TARGET_FILE:animera>
           ${ANIMERA_CAPTURE_DIR}/01_01.bvh ${CMAKE_CURRENT_SOURCE_DIR} ${group})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)
endforeach()
# The DDS output across the same hosts: Cyclone's discovery over the bridge, `animera dds-listen` on
# two nodes.
add_test(NAME netns.dds COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/netns/dds_test.sh $<TARGET_FILE:animera>
         ${ANIMERA_CAPTURE_DIR}/01_01.bvh ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(netns.dds PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)
# Clock deliveries on the wall clock's grid across hosts: two servers and a render node recording both.
add_test(NAME netns.aligned_clocks COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/netns/aligned_clocks_test.sh $<TARGET_FILE:animera>
         ${ANIMERA_CAPTURE_DIR}/01_01.bvh ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(netns.aligned_clocks PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)
# The replay guard on keyed datagrams' nonces, without sockets.
animera_test(replay_guard_test)
target_link_libraries(replay_guard_test PRIVATE animera_protocols_shared_key)
# The known answers in shared_key_test.cc, computed again by implementations we did not write (OpenSSL
# through Debian's python3-cryptography).
add_test(NAME shared_key.reference
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/shared_key_reference.py ${CMAKE_CURRENT_SOURCE_DIR}/shared_key_test.cc)

# The web viewer: its model, and the running viewer's feed read over a WebSocket (nlohmann-json reads
# its JSON) and compared with the server's frames and stats.
animera_test(viewer_test)
target_sources(viewer_test PRIVATE viewer_feed_test.cc viewer_files_test.cc viewer_access_test.cc)
target_link_libraries(viewer_test PRIVATE animera_viewer animera_client)
# The files beside a glTF that the viewer serves, from the glTF's JSON.
animera_test(gltf_references_test)
target_link_libraries(gltf_references_test PRIVATE animera_viewer)

# The viewer in a real browser: headless Chromium (tools/setup.sh installs it) loads the page from
# `animera serve --viewer` fed by `animera play`; skipped only when Chromium is absent. Serial, as the
# browser's software rendering takes a core; the screenshot lands in the build directory.
add_test(NAME viewer.browser
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/viewer/browser_test.py $<TARGET_FILE:animera>
          ${ANIMERA_CAPTURE_DIR}/01_01.bvh ${CMAKE_CURRENT_BINARY_DIR}/viewer)
set_tests_properties(viewer.browser PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE TIMEOUT 600)
# A character drawn as its skinned mesh in headless Chromium: castle-game-engine-doc's avatar.gltf walking
# onto itself; skipped when Chromium or the avatar is absent.
add_test(NAME viewer.mesh
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/viewer/mesh_test.py $<TARGET_FILE:animera> ${CMAKE_CURRENT_BINARY_DIR}/viewer)
set_tests_properties(viewer.mesh PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE TIMEOUT 300)
# The same for a configuration's glTF character under `animera serve --config`, fed by `animera play`; an
# FBX character drawn with volumes; every path but the configured character's file refused.
add_test(NAME viewer.serve_mesh
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/viewer/serve_mesh_test.py $<TARGET_FILE:animera> ${CMAKE_CURRENT_BINARY_DIR}/viewer)
set_tests_properties(viewer.serve_mesh PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE TIMEOUT 300)
# Planted feet in the browser: HumanIK twice, contacts off and on, side by side and labelled, a disc under
# a planted foot of the one with contacts on (docs/viewer.md, Contacts).
add_test(NAME viewer.browser_contacts
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/viewer/contacts_browser_test.py $<TARGET_FILE:animera>
          ${ANIMERA_CAPTURE_DIR}/01_01.bvh ${CMAKE_CURRENT_BINARY_DIR}/viewer)
set_tests_properties(viewer.browser_contacts PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE TIMEOUT 600)
# The timeline of `animera view` in the browser: pause, scrub, step, loop and speed, the pose shown at each
# frame against the file's (docs/viewer.md, The timeline); it saves the screenshot docs/view-timeline.png is.
add_test(NAME viewer.timeline
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/viewer/timeline_test.py $<TARGET_FILE:animera>
          ${ANIMERA_CAPTURE_DIR}/01_01.bvh ${CMAKE_CURRENT_BINARY_DIR}/viewer)
set_tests_properties(viewer.timeline PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE TIMEOUT 600)
# One host's slow connections flood the viewer (the server's open-file limit set to 1024): page loads from
# another keep working, the log stays short and the server idle.
add_test(NAME viewer.connection_flood
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/viewer/connection_flood_test.py $<TARGET_FILE:animera>)
set_tests_properties(viewer.connection_flood PROPERTIES TIMEOUT 120)
# `animera view` with no live source: a recording made here, a BVH capture, a character without a clip.
# `animera view --listen GROUP:PORT`: the viewer on a server's multicast destination (on `lo`), showing
# the pose the server's own viewer shows for that output.
add_test(NAME viewer.view_group
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/viewer/view_group_test.py $<TARGET_FILE:animera> ${ANIMERA_CAPTURE_DIR}/01_01.bvh)
set_tests_properties(viewer.view_group PROPERTIES TIMEOUT 120)
add_test(NAME viewer.view_files
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/viewer/view_files_test.py $<TARGET_FILE:animera>
          ${ANIMERA_CAPTURE_DIR}/01_01.bvh ${PROJECT_SOURCE_DIR}/src/io/characters/humanik.skel ${CMAKE_CURRENT_BINARY_DIR}/viewer)
set_tests_properties(viewer.view_files PROPERTIES TIMEOUT 300)

# The server as a process: signals, reloads, the embedded default.
add_test(NAME cli.serve_signals COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/serve_signals_test.sh $<TARGET_FILE:animera>)
add_test(NAME cli.serve_vmc_out_survives_reload
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/serve_vmc_reload_test.sh $<TARGET_FILE:animera> ${ANIMERA_CAPTURE_DIR}/01_01.bvh)
add_test(NAME cli.shared_key
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/shared_key_test.sh $<TARGET_FILE:animera> ${ANIMERA_CAPTURE_DIR}/01_01.bvh)
# --quiet against a live server: record --subscribe and dds-listen print nothing, and still do their work.
add_test(NAME cli.quiet
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/quiet_test.sh $<TARGET_FILE:animera> ${ANIMERA_CAPTURE_DIR}/01_01.bvh ${PROJECT_SOURCE_DIR})
set_tests_properties(cli.quiet PROPERTIES TIMEOUT 60)
add_test(NAME cli.serve_embedded_default_runs
  COMMAND animera serve --duration 0.3 --ingress 127.0.0.1:0 --subscribers 127.0.0.1:0 --no-display)
set_tests_properties(cli.serve_embedded_default_runs PROPERTIES FAIL_REGULAR_EXPRESSION "reachable beyond")
# Bound beyond loopback with no allowlist: a warning naming the address and the setting.
add_test(NAME cli.serve_warns_when_open_to_the_network
  COMMAND animera serve --duration 0.2 --ingress 0.0.0.0:0 --subscribers 127.0.0.1:0 --no-display --quiet)
set_tests_properties(cli.serve_warns_when_open_to_the_network PROPERTIES
  PASS_REGULAR_EXPRESSION "warning: ingress 0\\.0\\.0\\.0:[0-9]+ is reachable beyond this machine.*allow sources")
# The viewer beyond loopback with no allowlist: the same warning; on loopback, none.
add_test(NAME cli.serve_viewer_warns_when_open_to_the_network
  COMMAND animera serve --duration 0.3 --ingress 127.0.0.1:0 --subscribers 127.0.0.1:0 --viewer 0.0.0.0:0 --no-display --quiet)
set_tests_properties(cli.serve_viewer_warns_when_open_to_the_network PROPERTIES
  PASS_REGULAR_EXPRESSION "warning: viewer 0\\.0\\.0\\.0:[0-9]+ is reachable beyond this machine.*allow subscribers")
add_test(NAME cli.serve_viewer_on_loopback_is_quiet
  COMMAND animera serve --duration 0.3 --ingress 127.0.0.1:0 --subscribers 127.0.0.1:0 --viewer 127.0.0.1:0 --no-display)
set_tests_properties(cli.serve_viewer_on_loopback_is_quiet PROPERTIES
  PASS_REGULAR_EXPRESSION "viewer http://127\\.0\\.0\\.1:[0-9]+/" FAIL_REGULAR_EXPRESSION "reachable beyond")
add_test(NAME cli.serve_rejects_bad_config COMMAND animera serve --config ${CMAKE_CURRENT_SOURCE_DIR}/data/formats/humanoid.skel)
set_tests_properties(cli.serve_rejects_bad_config PROPERTIES WILL_FAIL TRUE)

# The running server's allocations, per thread.
animera_test(server_allocation_test)
target_link_libraries(server_allocation_test PRIVATE animera_server animera_client)
target_link_options(server_allocation_test PRIVATE -rdynamic)  # function names in the stacks it prints on a failure

# The counting allocator of the tests that show a path allocates nothing. An object library, so the
# replacement operator new is always linked in.
add_library(animera_test_allocations OBJECT allocation_counter.cc)
foreach(t allocation_test server_allocation_test client_transport_test client_subscriber_test)
  target_link_libraries(${t} PRIVATE animera_test_allocations)
endforeach()

# The tools around the server: the BVH player against a bare socket, the recording format, and
# play -> serve -> record -> dump / replay end to end.
add_library(animera_test_tools STATIC tools_support.cc)
target_link_libraries(animera_test_tools PUBLIC animera_tools animera_test_support GTest::gtest)
foreach(t player_test recording_test tools_e2e_test replay_sessions_test)
  animera_test(${t})
  target_link_libraries(${t} PRIVATE animera_tools animera_test_loopback animera_test_tools)
endforeach()
target_sources(tools_e2e_test PRIVATE tools_e2e_recorder_test.cc tools_e2e_replay_test.cc)
# `view`'s timeline: the page's commands, the channel to the player, the playhead, the driven player.
animera_test(timeline_test)
target_link_libraries(timeline_test PRIVATE animera_tools animera_viewer animera_test_loopback animera_test_tools animera_test_allocations)
target_link_libraries(replay_sessions_test PRIVATE animera_test_allocations)
# Every mocap system we take, played as its software streams it, through its listener, to a recorder.
animera_test(systems_test)
target_link_libraries(systems_test PRIVATE animera_tools animera_emulators animera_test_loopback animera_test_tools)

# The tools as a user runs them, including the cases that must fail.
add_test(NAME cli.play_help COMMAND animera play --help)
add_test(NAME cli.record_help COMMAND animera record --help)
add_test(NAME cli.replay_help COMMAND animera replay --help)
add_test(NAME cli.dump_help COMMAND animera dump --help)
add_test(NAME cli.dds_listen_help COMMAND animera dds-listen --help)
set_tests_properties(cli.dds_listen_help PROPERTIES PASS_REGULAR_EXPRESSION "usage: animera dds-listen --topic T")
# dds-listen's wrong command lines: each refused with exit code 2, naming what is wrong.
set(dds_listen_usage [=[
for case in ":needs --topic" "--topic t --qos fast:--qos expects reliable or best-effort" \
            "--topic t --domain 233:--domain expects a whole number from 0 to 232" \
            "--topic t --samples 0:--samples expects a whole number" "--topic t --duration 0:--duration must be positive" \
            "--topic t extra:unexpected argument 'extra'"; do
  err=$("$1" dds-listen ${case%%:*} 2>&1) ; rc=$?
  test $rc = 2 || { echo "'${case%%:*}': exit code $rc"; exit 1; }
  echo "$err" | grep -q -- "${case#*:}" || { echo "'${case%%:*}': $err"; exit 1; }
done
]=])
add_test(NAME cli.dds_listen_usage COMMAND sh -c "${dds_listen_usage}" sh $<TARGET_FILE:animera>)
# No server listening: the refused sends are counted and reported, and play still succeeds.
set(play_without_server [=[
out=$("$1" play "$2" --to 127.0.0.1:9 --frames 30 --fps 300) || exit 1
echo "$out"
echo "$out" | grep -q "sent 30 frames"
]=])
add_test(NAME cli.play_without_server
  COMMAND sh -c "${play_without_server}" sh $<TARGET_FILE:animera> ${ANIMERA_CAPTURE_DIR}/01_01.bvh)
# As a mocap system: retargeted onto its skeleton first; an unknown system is refused with the list.
set(play_as [=[
out=$("$1" play "$2" --as mocopi --to 127.0.0.1:9 --frames 30 --fps 300) || exit 1
echo "$out"
echo "$out" | grep -q "onto mocopi: mapped" || exit 1
echo "$out" | grep -q "sent 30 frames" || exit 1
err=$("$1" play "$2" --as nosuch 2>&1) && exit 1
echo "$err"
echo "$err" | grep -q "unknown system 'nosuch' to play as (mocopi" || exit 1
err=$("$1" play "$2" --as mocopi --stream x 2>&1) && exit 1
echo "$err" | grep -q "does not apply with --as" || exit 1
err=$("$1" play "$2" --as mocopi --to 127.0.0.1:9,127.0.0.1:10 2>&1) && exit 1
echo "$err" | grep -q "an emulated system plays to one server"
]=])
add_test(NAME cli.play_as_a_system
  COMMAND sh -c "${play_as}" sh $<TARGET_FILE:animera> ${ANIMERA_CAPTURE_DIR}/01_01.bvh)
# SIGINT stops play cleanly, and it still prints what it sent. Sent once play says it has begun: a
# background job of a script starts with SIGINT ignored until play installs its handler.
set(play_sigint [=[
"$1" play "$2" --to 127.0.0.1:9 --loop > "$3" &
pid=$!
i=0
while ! grep -q "^play: .* frames at" "$3"
do
  sleep 0.05
  i=$((i + 1))
  test $i -lt 600 || { kill $pid; exit 1; }
done
kill -INT $pid
wait $pid || exit 1
cat "$3"
grep -q "stopped" "$3"
]=])
add_test(NAME cli.play_stops_on_sigint
  COMMAND sh -c "${play_sigint}" sh $<TARGET_FILE:animera> ${ANIMERA_CAPTURE_DIR}/01_01.bvh
          ${CMAKE_CURRENT_BINARY_DIR}/cli_play_sigint.out)
# record --listen on an ephemeral port, play into it, SIGINT: every datagram recorded, dump reads
# them all, and the same file cut short makes dump fail naming the cut.
set(record_play_dump [=[
set -e
rm -f "$3.rec" "$3.out" "$3.cut" "$3.err"
"$1" record --out "$3.rec" --listen 127.0.0.1:0 > "$3.out" &
pid=$!
i=0
while ! grep -q "listening on" "$3.out"
do
  sleep 0.05
  i=$((i + 1))
  test $i -lt 100
done
port=$(sed -n 's/.*listening on 127.0.0.1:\([0-9]*\).*/\1/p' "$3.out")
"$1" play "$2" --to 127.0.0.1:$port --frames 20 --fps 200 --quiet
sleep 0.3
kill -INT $pid
wait $pid
cat "$3.out"
grep -q "recorded 21 records" "$3.out"
"$1" dump "$3.rec" | grep -q "summary: 21 records"
"$1" replay "$3.rec" --to 127.0.0.1:9 --speed 4 | grep -q "21 records selected"
size=$(wc -c < "$3.rec")
head -c $((size - 5)) "$3.rec" > "$3.cut"
if "$1" dump "$3.cut" > /dev/null 2> "$3.err"
then
  exit 1
fi
cat "$3.err"
grep -q "cut short" "$3.err"
]=])
add_test(NAME cli.record_play_dump_replay
  COMMAND sh -c "${record_play_dump}" sh $<TARGET_FILE:animera> ${ANIMERA_CAPTURE_DIR}/01_01.bvh
          ${CMAKE_CURRENT_BINARY_DIR}/cli_record)
add_test(NAME cli.dump_rejects_a_bvh COMMAND animera dump ${ANIMERA_CAPTURE_DIR}/01_01.bvh)
set_tests_properties(cli.dump_rejects_a_bvh PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.dump_rejects_missing_file COMMAND animera dump ${CMAKE_CURRENT_BINARY_DIR}/no_such_recording.rec)
set_tests_properties(cli.dump_rejects_missing_file PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.replay_rejects_a_bvh COMMAND animera replay ${ANIMERA_CAPTURE_DIR}/01_01.bvh --to 127.0.0.1:9)
set_tests_properties(cli.replay_rejects_a_bvh PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.play_rejects_fps_and_speed COMMAND animera play ${ANIMERA_CAPTURE_DIR}/01_01.bvh --fps 30 --speed 2)
set_tests_properties(cli.play_rejects_fps_and_speed PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.record_rejects_both_modes
  COMMAND animera record --out ${CMAKE_CURRENT_BINARY_DIR}/cli_both.rec --listen 127.0.0.1:0 --subscribe 127.0.0.1:1)
set_tests_properties(cli.record_rejects_both_modes PROPERTIES WILL_FAIL TRUE)

# The live demo end to end, shortened.
add_test(NAME cli.demo_short COMMAND animera demo --seconds 1.5)

# The tools with VMC: OSC listing and CSV, and a server's --vmc-out recorded, dumped and replayed to a
# liblo marionette (Debian's python3-liblo, run with /usr/bin/python3).
animera_test(vmc_tools_test)
target_sources(vmc_tools_test PRIVATE vmc_tools_liblo_test.cc)
target_link_libraries(vmc_tools_test PRIVATE animera_tools animera_test_loopback animera_test_tools)

# record --listen takes a server's VMC output; dump lists it as OSC and writes the VMC CSV.
set(vmc_record_dump [=[
set -e
rm -f "$3.rec" "$3.out" "$3.serve" "$3.dump" "$3.csv"
"$1" record --out "$3.rec" --listen 127.0.0.1:0 > "$3.out" &
record=$!
i=0
while ! grep -q "listening on" "$3.out" 2> /dev/null
do
  sleep 0.05
  i=$((i + 1))
  test $i -lt 100
done
port=$(sed -n 's/.*listening on 127.0.0.1:\([0-9]*\).*/\1/p' "$3.out")
"$1" serve --vmc-out 127.0.0.1:$port --ingress 127.0.0.1:0 --subscribers 127.0.0.1:0 --no-display > "$3.serve" &
serve=$!
i=0
while ! grep -q "^  ingress" "$3.serve" 2> /dev/null
do
  sleep 0.05
  i=$((i + 1))
  test $i -lt 100
done
ingress=$(sed -n 's/^  ingress \(127\.0\.0\.1:[0-9]*\).*/\1/p' "$3.serve")
"$1" play "$2" --to $ingress --frames 20 --fps 120 --quiet
sleep 0.3
kill -INT $serve
wait $serve
kill -INT $record
wait $record
cat "$3.out"
grep -q "OSC datagrams, [1-9][0-9]* VMC frames" "$3.out"
"$1" dump "$3.rec" > "$3.dump"
head -5 "$3.dump"
grep -q "^        0      0.000000 .*  OSC bundle (time tag immediately): .*; VMC: root, " "$3.dump"
grep -q '^                                   /VMC/Ext/Bone/Pos ,sfffffff "Hips" ' "$3.dump"
grep -q '^                                   /VMC/Ext/Blend/Apply ,$' "$3.dump"
grep "^summary: " "$3.dump"
grep -q "^summary: .* OSC ([1-9][0-9]* VMC frames)$" "$3.dump"
"$1" dump "$3.rec" --csv > "$3.csv"
head -2 "$3.csv"
test "$(head -1 "$3.csv")" = "record,frame,arrival_ns,bone,px,py,pz,qx,qy,qz,qw"
grep -q "^[0-9]*,0,[0-9]*,Hips," "$3.csv"
]=])
add_test(NAME cli.vmc_record_dump
  COMMAND sh -c "${vmc_record_dump}" sh $<TARGET_FILE:animera> ${ANIMERA_CAPTURE_DIR}/01_01.bvh
          ${CMAKE_CURRENT_BINARY_DIR}/cli_vmc)

# VMC with the commands a user runs, against liblo both ways: serve --vmc-out fed by play, received by a
# liblo marionette (what EVMC4U would see) and equal to the offline retarget; the same frames encoded
# again by liblo into serve's VMC listener, retargeted onto HumanIK for record --subscribe, equal to the
# direct retarget within 1e-4 rad.
# docs/viewer.md's map of CMU onto castle's avatar, read from the page: it loads and maps every joint.
add_test(NAME cli.doc_avatar_map
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/doc_avatar_map_test.sh $<TARGET_FILE:animera> ${ANIMERA_CAPTURE_DIR}/01_01.bvh
          ${PROJECT_SOURCE_DIR}/docs)
set_tests_properties(cli.doc_avatar_map PROPERTIES SKIP_RETURN_CODE 77)

add_test(NAME cli.vmc_against_liblo
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/vmc_liblo_test.sh $<TARGET_FILE:animera> ${ANIMERA_CAPTURE_DIR}/01_01.bvh
          ${CMAKE_CURRENT_SOURCE_DIR})

# glTF output (io/gltf_writer.h), read back by importers we did not write: assimp and TinyGLTF's loader.
find_package(TinyGLTF REQUIRED)
find_package(assimp REQUIRED)
animera_test(gltf_writer_test)
target_sources(gltf_writer_test PRIVATE gltf_writer_skinned_test.cc gltf_writer_base_files_test.cc)
target_link_libraries(gltf_writer_test PRIVATE TinyGLTF::TinyGLTF assimp::assimp animera_test_allocations)
# The GLB container on its own, read back by TinyGLTF too.
animera_test(glb_test)
target_link_libraries(glb_test PRIVATE TinyGLTF::TinyGLTF)

# Characters written out and read back, and retargets written as glTF, as a user runs them.
set(inspect_out [=[
set -e
rm -f "$2.skel" "$2.glb" "$2.bvh"
"$1" inspect humanik --out "$2.skel" | grep -q "wrote $2.skel: 22 joints"
"$1" inspect "$2.skel" | grep -q "22 joints, axes up=+y,forward=+z,hand=right,unit=cm"
"$1" inspect humanik --out "$2.glb" | grep -q "wrote $2.glb: 22 joints"
"$1" inspect "$2.glb" | grep -q "22 joints, axes up=+y,forward=+z,hand=right,unit=m"
"$1" inspect humanik --out "$2.bvh" > /dev/null
"$1" inspect "$2.bvh" | grep -q "^  clips: one unnamed clip$"
]=])
add_test(NAME cli.inspect_out_and_back
  COMMAND sh -c "${inspect_out}" sh $<TARGET_FILE:animera> ${CMAKE_CURRENT_BINARY_DIR}/cli_inspect_out)
add_test(NAME cli.inspect_rejects_unknown_out COMMAND animera inspect humanik --out ${CMAKE_CURRENT_BINARY_DIR}/cli_inspect.txt)
set_tests_properties(cli.inspect_rejects_unknown_out PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.retarget_glb
  COMMAND animera retarget --source ${ANIMERA_CAPTURE_DIR}/01_01.bvh --target humanik --out ${CMAKE_CURRENT_BINARY_DIR}/cli_retarget.glb)
set_tests_properties(cli.retarget_glb PROPERTIES
  PASS_REGULAR_EXPRESSION "wrote .*cli_retarget.glb: 2752 frames x 22 joints, animation '01_01' on 22 nodes")
# Into a skinned character's own file (castle-game-engine-doc's avatar: meshes, materials, five clips),
# and the clip read back by name.
set(retarget_into_avatar [=[
set -e
"$1" retarget --source "$2" --target "$3" --out "$4.glb" 2> /dev/null | grep -q "into a copy of $3"
"$1" inspect "$4.glb" 2> /dev/null | grep -q "^  clips: 'bored', 'crouch', 'idle', 'run', 'walk', '01_01'$"
"$1" play "$4.glb" --clip 01_01 --to 127.0.0.1:9 --frames 3 --fps 300 2> /dev/null | grep -q "2752 frames"
]=])
add_test(NAME cli.retarget_into_avatar
  COMMAND sh -c "${retarget_into_avatar}" sh $<TARGET_FILE:animera> ${ANIMERA_CAPTURE_DIR}/01_01.bvh
          /usr/share/doc/castle-game-engine-doc/examples/fps_game/data/avatar/avatar.gltf ${CMAKE_CURRENT_BINARY_DIR}/cli_avatar)
# An unknown --clip fails with exit 1 and names the clips there are.
set(unknown_clip [=[
"$1" retarget --source "$2" --clip nope --target humanik --out "$3" 2> "$3.err"
rc=$?
cat "$3.err"
test $rc -eq 1 && grep -q "has no clip named 'nope' (clips: one unnamed clip)" "$3.err"
]=])
add_test(NAME cli.retarget_rejects_unknown_clip
  COMMAND sh -c "${unknown_clip}" sh $<TARGET_FILE:animera> ${ANIMERA_CAPTURE_DIR}/01_01.bvh ${CMAKE_CURRENT_BINARY_DIR}/cli_clip.glb)
# A .vrm is only ever a VRM (or glTF) target's own file with the animation added.
add_test(NAME cli.retarget_rejects_vrm_of_a_skeleton
  COMMAND animera retarget --source ${ANIMERA_CAPTURE_DIR}/01_01.bvh --target humanik --out ${CMAKE_CURRENT_BINARY_DIR}/cli_retarget.vrm)
set_tests_properties(cli.retarget_rejects_vrm_of_a_skeleton PROPERTIES WILL_FAIL TRUE)
# The load limit is raised (or lowered) for every command by ANIMERA_MAX_LOAD_MB: the Blender avatar's FBX
# measures just over 1 MiB (docs/formats.md, Limits).
add_test(NAME cli.load_limit_from_environment COMMAND animera inspect ${PROJECT_SOURCE_DIR}/tests/data/characters/avatar.fbx)
set_tests_properties(cli.load_limit_from_environment PROPERTIES ENVIRONMENT ANIMERA_MAX_LOAD_MB=1
  PASS_REGULAR_EXPRESSION "avatar.fbx: reading it would take more than the load limit of 1.0 MiB")
add_test(NAME cli.load_limit_raised_from_environment COMMAND animera inspect ${PROJECT_SOURCE_DIR}/tests/data/characters/avatar.fbx)
set_tests_properties(cli.load_limit_raised_from_environment PROPERTIES ENVIRONMENT ANIMERA_MAX_LOAD_MB=2
  PASS_REGULAR_EXPRESSION "avatar.fbx: 17 joints")
# A plain glTF target (a skin, no VRM humanoid map) is no VRM either: refused, not written without VRM's extension.
add_test(NAME cli.retarget_rejects_vrm_of_a_plain_gltf
  COMMAND animera retarget --source ${ANIMERA_CAPTURE_DIR}/01_01.bvh
          --target ${ANIMERA_CAPTURE_DIR}/../glTF2/simple_skin/simple_skin.gltf --out ${CMAKE_CURRENT_BINARY_DIR}/cli_plain.vrm)
set_tests_properties(cli.retarget_rejects_vrm_of_a_plain_gltf PROPERTIES
  PASS_REGULAR_EXPRESSION "cli_plain.vrm: a .vrm is written into a VRM target's own file; .*simple_skin.gltf is a glTF without a VRM humanoid map")

# The loop thread's priority: the rule on invented rights, without privileges.
animera_test(realtime_test)
target_link_libraries(realtime_test PRIVATE animera_server)
# The worker pool: results back on the loop thread, and at once to a real-time loop on one core.
animera_test(worker_pool_test)
target_link_libraries(worker_pool_test PRIVATE animera_server)
# Delivery timing (src/timing) against analytic motion.
animera_test(timing_test)
target_sources(timing_test PRIVATE timing_clocks_test.cc timing_parts_test.cc)
target_link_libraries(timing_test PRIVATE animera_timing animera_test_allocations)
# SMPTE timecode (src/timing/timecode.h) against a frame-by-frame oracle over a day at every rate.
animera_test(timecode_test)
target_link_libraries(timecode_test PRIVATE animera_timing)

# Delivery on the server's clock, end to end: the player, the server, a recorder and a VMC receiver.
animera_test(delivery_e2e_test)
target_link_libraries(delivery_e2e_test PRIVATE animera_tools animera_test_loopback animera_test_tools)
# The timing benchmark as a smoke run: one capture, one display rate, every mode, the goals and the JSON.
add_test(NAME cli.bench_timing_smoke COMMAND animera bench timing --quick)
set_tests_properties(cli.bench_timing_smoke PROPERTIES RUN_SERIAL TRUE
  PASS_REGULAR_EXPRESSION "\"benchmark\":\"timing\".*\"mode\":\"clock D=1\",\"now_p50\":[0-9].*\"arrival\":\"real\\+30ms\",\"display_hz\":90,\"mode\":\"predict auto\",\"now_p50\":[0-9].*\"goals\":\\{"
  FAIL_REGULAR_EXPRESSION "runtime error|Sanitizer|animera: error")

# A protocol is one registry row: a test-only decoder and encoder through the real server.
animera_test(registry_test)
target_link_libraries(registry_test PRIVATE animera_test_loopback animera_client)

# The engine's rooms on their own: the outbox, and admission.
foreach(t outbox_test admission_test)
  animera_test(${t})
  target_link_libraries(${t} PRIVATE animera_engine)
endforeach()
target_link_libraries(outbox_test PRIVATE animera_test_allocations)

# The longest tests defined here (seconds of real time each) start first, so that they run beside the
# many short ones instead of after them: ctest starts the costliest first on a fresh build.
set_tests_properties(cli.shared_key cli.vmc_against_liblo viewer.view_files cli.demo_short PROPERTIES COST 1000)

# The DDS output end to end (a reader in another process on loopback), its destination line, its ring.
animera_test(dds_test)
target_link_libraries(dds_test PRIVATE animera_tools animera_test_loopback animera_test_tools)
# `animera dds-listen`'s room: the samples of a topic as lines or CSV rows, and its stops.
animera_test(dds_listen_test)
target_link_libraries(dds_listen_test PRIVATE animera_tools animera_test_loopback animera_test_tools)

# Clock deliveries on the wall clock's grid: two servers fed the same source tick together.
animera_test(aligned_clock_test)
target_link_libraries(aligned_clock_test PRIVATE animera_client animera_protocols_native animera_test_loopback)
