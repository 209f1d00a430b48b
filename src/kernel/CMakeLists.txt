# SPDX-License-Identifier: MIT
# The retarget table and the job that runs it: ISA detection and the scalar / AVX2 / AVX-512 backends.
animera_library(kernel isa.cc retarget_table.cc retarget_job.cc blocks_scalar.cc)

# SIMD backends are compiled for their ISA in their own files and chosen at run time, so one binary
# runs on any x86-64. The scalar-reference build leaves them out entirely.
if(NOT ANIMERA_SCALAR_REFERENCE AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  target_sources(animera_kernel PRIVATE blocks_avx2.cc blocks_avx512.cc)
  set_source_files_properties(blocks_avx2.cc PROPERTIES SKIP_PRECOMPILE_HEADERS ON COMPILE_OPTIONS "-mavx2;-mfma")
  # GCC 12's avx512fintrin.h builds results from deliberately undefined vectors, which
  # -Wmaybe-uninitialized misreads; the warning is silenced for this file only.
  set_source_files_properties(blocks_avx512.cc PROPERTIES SKIP_PRECOMPILE_HEADERS ON
    COMPILE_OPTIONS "-mavx512f;-mavx512vl;-mavx512dq;-mfma;-Wno-maybe-uninitialized")
  target_compile_definitions(animera_kernel PUBLIC ANIMERA_HAVE_X86_SIMD=1)
endif()
if(ANIMERA_SCALAR_REFERENCE)
  target_compile_definitions(animera_kernel PUBLIC ANIMERA_SCALAR_REFERENCE=1)
endif()
