# SPDX-License-Identifier: MIT
# Benchmarks, and the code `animera bench` runs: animera_bench (its row in cmake/architecture.cmake)
# carries the three libraries below and the tree of bench/'s headers, included as "bench/...".
animera_library(bench INTERFACE)
target_link_libraries(animera_bench INTERFACE animera_bench_kernels animera_bench_network animera_bench_timing
  animera_bench_contacts)

# The competing kernels (naive world-space, GLM AoS, ours, memcpy) live in one library so that the
# Google Benchmark program and `animera bench kernel` measure exactly the same code.
add_library(animera_bench_kernels STATIC kernel_competitors.cc kernel_table.cc synthetic_rig.cc)
target_link_libraries(animera_bench_kernels PUBLIC animera_rig)
# The GLM competitor once per ISA, compiled with the flags of the kernel backend it is timed against and
# under the same condition as the backends (src/kernel/CMakeLists.txt); glm_view.h says how GLM's
# inline templates are kept from leaking out of these files.
if(NOT ANIMERA_SCALAR_REFERENCE AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  target_sources(animera_bench_kernels PRIVATE glm_avx2.cc glm_avx512.cc)
  set_source_files_properties(glm_avx2.cc PROPERTIES SKIP_PRECOMPILE_HEADERS ON COMPILE_OPTIONS "-mavx2;-mfma")
  set_source_files_properties(glm_avx512.cc PROPERTIES SKIP_PRECOMPILE_HEADERS ON COMPILE_OPTIONS "-mavx512f;-mavx512vl;-mavx512dq;-mfma")
endif()

# The network benchmarks: the server against a raw relay doing no work, in the same run.
# The latency benchmark's paths are rooms of their own: the server (our protocol in), the relay, a mocap
# system's protocol in (fed by its emulator, or by the VMC performer).
add_library(animera_bench_network STATIC latency_bench.cc latency_client.cc server_path.cc relay_path.cc viewer_page.cc
    source_path.cc dds_path.cc vmc_performer.cc throughput_bench.cc throughput_report.cc flood_bench.cc server_process.cc raw_relay.cc
    subscriptions.cc svg_plot.cc fanout_bench.cc)
target_link_libraries(animera_bench_network PUBLIC animera_bench_kernels animera_server animera_viewer animera_client
    animera_tools)

if(ANIMERA_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(kernel_bench kernel_bench.cc)
  target_link_libraries(kernel_bench PRIVATE animera_bench_kernels benchmark::benchmark)
  add_executable(engine_bench engine_bench.cc)
  target_link_libraries(engine_bench PRIVATE animera_bench_network benchmark::benchmark)
  # The load cases make their FBX input with assimp's exporter.
  find_package(assimp REQUIRED)
  add_executable(io_bench io_bench.cc)
  target_link_libraries(io_bench PRIVATE animera_io animera_bench_kernels assimp::assimp benchmark::benchmark)
endif()

# Delivery timing over real captures with simulated arrivals (and this machine's own, recorded live).
add_library(animera_bench_timing STATIC timing_bench.cc timing_arrivals.cc)
target_link_libraries(animera_bench_timing PUBLIC animera_tools animera_server animera_timing)

# Foot contacts on real captures: rotation copy against contacts on (docs/contacts.md).
add_library(animera_bench_contacts STATIC contacts_bench.cc)
target_link_libraries(animera_bench_contacts PUBLIC animera_io animera_contacts)

foreach(target animera_bench_kernels animera_bench_network animera_bench_timing animera_bench_contacts kernel_bench engine_bench io_bench)
  if(TARGET ${target})
    animera_reuse_pch(${target})
  endif()
endforeach()
