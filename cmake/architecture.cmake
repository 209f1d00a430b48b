# SPDX-License-Identifier: MIT
# The architecture in one table: each folder (src/FOLDER, or DIRECTORY) is one library, animera_FOLDER
# with '/' as '_', and uses only the folders on its row and what those use in turn. Read by the build
# (cmake/walls.cmake: each library is linked to its row and sees only the headers of its uses) and by
# cmake/check_layering.cmake (every include in src/, bench/ and tests/ is checked against it).
# docs/architecture.md says what each folder holds. A new folder is one row here, below the folders it
# uses, and a CMakeLists.txt in it calling animera_library.
#
#   animera_folder(FOLDER [USES folder...] [HIDES folder...] [FILES path...] [DIRECTORY path]
#                  [FLATBUFFERS] [PROTOCOL_HEADERS] [IDL_TYPES])
#     USES              the folders it includes and links (each named on an earlier row); the rows that
#                       use it may include them too
#     HIDES             folders it includes and links that the rows using it may not include: their
#                       code is linked, their headers are not seen
#     FILES             its files that lie outside its folder (paths from the repository's top)
#     DIRECTORY         where the folder is, when not src/FOLDER
#     FLATBUFFERS       may include <flatbuffers/...>: it reads or builds native messages itself
#     PROTOCOL_HEADERS  may include the headers flatc generates (protocol/*_generated.h), and links them
#     IDL_TYPES         may include the C types idlc generates from protocol/*.idl (protocol/pose.h), and
#                       links them and Cyclone DDS

animera_folder(base)
animera_folder(math                 USES base)
animera_folder(timing               USES math)
animera_folder(kernel               USES math)
animera_folder(rig                  USES kernel)
animera_folder(io                   USES rig)
# Contact-aware retargeting after the kernel (docs/contacts.md): read by the engine's outputs and the
# offline retarget alike.
animera_folder(contacts             USES rig)
animera_folder(net                  USES base)
# The seams: the top-level files of src/protocols (ingress.h, egress.h, control.h, datagram.h,
# drop_reason, sequence).
animera_folder(protocols            USES rig timing net)
animera_folder(protocols/shared_key USES base)
animera_folder(protocols/native     USES protocols FLATBUFFERS PROTOCOL_HEADERS)
animera_folder(protocols/osc)
animera_folder(protocols/vmc        USES protocols protocols/osc)
# The mocap systems' streams, each a folder (docs/suits.md).
animera_folder(protocols/mocopi     USES protocols)
animera_folder(protocols/xsens      USES protocols)
animera_folder(protocols/axis       USES protocols)
animera_folder(protocols/natnet     USES protocols)
animera_folder(protocols/rokoko     USES protocols)
# The DDS output (Cyclone DDS): the pose topic's encoder, and the publisher the shell hands frames to.
animera_folder(protocols/dds        USES protocols IDL_TYPES)
# The registries: a row per ingress protocol (listeners) and per output format.
# Its users see the rows, not the protocols behind them.
animera_folder(protocols/registry   USES protocols HIDES protocols/native protocols/vmc
                                    protocols/mocopi protocols/xsens protocols/axis protocols/natnet
                                    protocols/rokoko protocols/dds)
animera_folder(engine               USES protocols contacts)
# The shell knows the registries' rows, not the protocols behind them.
animera_folder(server               USES engine io protocols/registry protocols/shared_key)
animera_folder(viewer               USES server)
animera_folder(client               USES protocols protocols/native protocols/shared_key protocols/dds timing net FLATBUFFERS
                                    IDL_TYPES)
# Mocap systems imitated, for `play --as`: apart from protocols/, so an emulator and the decoder it
# feeds share no code.
animera_folder(emulators            USES rig net)
animera_folder(tools                USES client protocols/osc emulators FLATBUFFERS)
animera_folder(bench                USES viewer tools io DIRECTORY bench)
animera_folder(cli                  USES viewer tools io bench)

# The files of tests/ and bench/ that read or build the wire format's bytes themselves, and so may
# include <flatbuffers/...> and protocol/*_generated.h (tests/ has no row: it may include every folder).
set(ANIMERA_WIRE_FORMAT_FILES
  bench/server_path.h
  bench/server_path.cc
  bench/source_path.cc
  bench/throughput_bench.cc
  bench/flood_bench.cc
  tests/native_client.h)
