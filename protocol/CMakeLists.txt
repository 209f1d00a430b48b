# SPDX-License-Identifier: MIT
# The wire protocol: C++ headers generated from the schemas by flatc at build time (never committed).
find_package(FlatBuffers REQUIRED)

set(ANIMERA_SCHEMAS common source_frame skeleton_announcement subscription subscription_ack target_frame
    stats_request stats challenge output_description)
set(generated_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(generated_headers)
foreach(schema ${ANIMERA_SCHEMAS})
  set(header ${generated_dir}/protocol/${schema}_generated.h)
  add_custom_command(
    OUTPUT ${header}
    COMMAND flatbuffers::flatc --cpp --cpp-std c++17 --scoped-enums --gen-mutable -o ${generated_dir}/protocol
            ${CMAKE_CURRENT_SOURCE_DIR}/${schema}.fbs
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${schema}.fbs ${CMAKE_CURRENT_SOURCE_DIR}/common.fbs
    COMMENT "flatc ${schema}.fbs"
    VERBATIM)
  list(APPEND generated_headers ${header})
endforeach()
add_custom_target(animera_protocol_headers DEPENDS ${generated_headers})

add_library(animera_protocol INTERFACE)
add_dependencies(animera_protocol animera_protocol_headers)
target_include_directories(animera_protocol INTERFACE ${generated_dir})
target_link_libraries(animera_protocol INTERFACE flatbuffers::flatbuffers)
