cmake_minimum_required(VERSION 3.25)
project(pare VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PARE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PARE_BUILD_BENCH "Build the benchmarks" ON)
set(PARE_SANITIZE "" CACHE STRING "Sanitizers: '', 'address,undefined' or 'thread'")
# libFuzzer targets (fuzz/, scripts/fuzz.sh); clang only. Every library is
# instrumented for coverage so the fuzzers can steer by it.
option(PARE_FUZZ "Build the libFuzzer targets in fuzz/" OFF)
# CI builds with it: a new warning fails the build instead of scrolling past.
option(PARE_STRICT "Treat warnings as errors" OFF)
# Each target compiles its heavy third-party headers (CLI11, nlohmann_json,
# spdlog, GoogleTest) once instead of in every file; the test command's two
# builds from a fresh clone depend on it.
option(PARE_PCH "Precompiled headers for the heavy third-party headers" ON)

add_compile_options(-Wall -Wextra -Wpedantic)
# note: the same input gives the same bytes on every machine only if no build
# fuses a multiply and an add that another build rounds twice. GCC fuses by
# default in C++ wherever the target has FMA (aarch64, or x86-64 with
# -march=native: every output changed), clang within an expression. Off,
# each operation rounds as written on every target.
add_compile_options(-ffp-contract=off)
# Code for this machine's processor. With the line above the output bytes are
# the same as a portable build's; on the 2-core x86-64 machine of bench/ the
# engine took 0.95 of the time.
option(PARE_NATIVE "Compile for this machine's processor (-march=native)" OFF)
if(PARE_NATIVE)
  add_compile_options(-march=native)
endif()
if(PARE_STRICT)
  add_compile_options(-Werror)
endif()
if(PARE_SANITIZE)
  add_compile_options(-fsanitize=${PARE_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${PARE_SANITIZE})
endif()
if(PARE_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(TBB CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(OpenMP COMPONENTS CXX)
find_package(ZLIB REQUIRED)

# pare_precompile(target header...): precompiled headers when PARE_PCH is on.
function(pare_precompile target)
  if(PARE_PCH)
    target_precompile_headers(${target} PRIVATE ${ARGN})
  endif()
endfunction()

# Dependencies run one way: core <- engine, io, metrics, extract; engine <-
# partition; partition, io, metrics, extract <- pipeline <- server <- cli.
add_subdirectory(core)
add_subdirectory(engine)
add_subdirectory(io)
add_subdirectory(metrics)
add_subdirectory(extract)
add_subdirectory(partition)
add_subdirectory(pipeline)
add_subdirectory(server)
add_subdirectory(cli)

if(PARE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PARE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(PARE_FUZZ)
  add_subdirectory(fuzz)
endif()
