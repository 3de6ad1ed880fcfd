# libFuzzer targets, one per reader (scripts/fuzz.sh builds and runs them).
# Configure with clang and -DPARE_FUZZ=ON -DPARE_SANITIZE=address,undefined: the
# top-level file then instruments every pare library for coverage
# (-fsanitize=fuzzer-no-link), and each target links libFuzzer's main here.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PARE_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()

# name -> the libraries its reader lives in.
set(_pare_fuzz_targets ply ply_stream stl obj drc draco_stream glb nifti nrrd dicom job_options job_request)
foreach(name IN LISTS _pare_fuzz_targets)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${name} PRIVATE pare_io pare_core)
endforeach()
# io/src/io_common.h is io's documented internal header: this target drives the
# streaming PLY parser directly.
target_include_directories(fuzz_ply_stream PRIVATE ${PROJECT_SOURCE_DIR}/io/src)
target_link_libraries(fuzz_job_options PRIVATE pare_server)
# Whole HTTP requests go through the daemon's front and routes, internal to server/.
target_link_libraries(fuzz_job_request PRIVATE pare_server PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
target_include_directories(fuzz_job_request PRIVATE ${PROJECT_SOURCE_DIR}/server/src)

# Seeds: drawn by a small program, never committed (make_seeds.cpp).
add_executable(pare_fuzz_make_seeds make_seeds.cpp)
target_link_libraries(pare_fuzz_make_seeds PRIVATE pare_io pare_core ZLIB::ZLIB)
add_custom_target(fuzz_seeds
  COMMAND pare_fuzz_make_seeds ${CMAKE_CURRENT_BINARY_DIR}/seeds
  COMMENT "Writing the fuzz seed corpora to ${CMAKE_CURRENT_BINARY_DIR}/seeds"
  VERBATIM)
add_custom_target(fuzz_all DEPENDS fuzz_seeds)
foreach(name IN LISTS _pare_fuzz_targets)
  add_dependencies(fuzz_all fuzz_${name})
endforeach()
