# SPDX-License-Identifier: MIT

# The competing kernels (naive world-space, GLM AoS, ours, memcpy) live in one library so that the
# Google Benchmark program and `animera bench kernel` measure exactly the same code.
add_library(animera_bench_kernels STATIC kernel_competitors.cc kernel_table.cc synthetic_rig.cc)
target_include_directories(animera_bench_kernels PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(animera_bench_kernels PUBLIC animera_rig)

# The network benchmarks: the server against a raw relay doing no work, in the same run.
add_library(animera_bench_network STATIC latency_bench.cc throughput_bench.cc raw_relay.cc svg_plot.cc)
target_link_libraries(animera_bench_network PUBLIC animera_bench_kernels animera_server)

if(ANIMERA_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(kernel_bench kernel_bench.cc)
  target_link_libraries(kernel_bench PRIVATE animera_bench_kernels benchmark::benchmark)
  add_executable(engine_bench engine_bench.cc)
  target_link_libraries(engine_bench PRIVATE animera_bench_network benchmark::benchmark)
endif()
