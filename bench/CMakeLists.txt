# Benchmarks: small programs over fixed inputs, one uniform line per case.
# See README.md here for what each measures and how to run it.

add_executable(pare_engine_bench engine_bench.cpp)
target_link_libraries(pare_engine_bench PRIVATE pare_engine pare_io pare_metrics)

# Draco forms against binary PLY: bytes, bits per triangle, encode/decode seconds.
add_executable(pare_draco_bench draco_bench.cpp)
target_link_libraries(pare_draco_bench PRIVATE pare_io pare_metrics)

# Seam bands of a chunked run; re-plans the chunks with partition's planner.
add_executable(pare_seam_density seam_density.cpp)
target_link_libraries(pare_seam_density PRIVATE pare_partition pare_io)

# meshoptimizer baseline, only when the library is installed
# (Debian: libmeshoptimizer-dev ships a CMake config; fall back to a plain search).
find_package(meshoptimizer CONFIG QUIET)
if(TARGET meshoptimizer::meshoptimizer)
  set(PARE_MESHOPT_TARGET meshoptimizer::meshoptimizer)
else()
  find_path(MESHOPT_INCLUDE_DIR meshoptimizer.h)
  find_library(MESHOPT_LIBRARY meshoptimizer)
  if(MESHOPT_INCLUDE_DIR AND MESHOPT_LIBRARY)
    add_library(pare_bench_meshopt UNKNOWN IMPORTED)
    set_target_properties(pare_bench_meshopt PROPERTIES
      IMPORTED_LOCATION "${MESHOPT_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${MESHOPT_INCLUDE_DIR}")
    set(PARE_MESHOPT_TARGET pare_bench_meshopt)
  endif()
endif()

if(PARE_MESHOPT_TARGET)
  add_executable(meshopt_baseline baselines/meshopt_baseline.cpp)
  target_link_libraries(meshopt_baseline PRIVATE pare_io ${PARE_MESHOPT_TARGET})
  message(STATUS "bench: meshopt_baseline enabled (${PARE_MESHOPT_TARGET})")
else()
  message(STATUS "bench: meshoptimizer not found, meshopt_baseline skipped (apt install libmeshoptimizer-dev)")
endif()
