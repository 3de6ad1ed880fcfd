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

# OpenMesh baseline (Decimater with ModQuadricT), only when OpenMesh is installed
# (Debian: libopenmesh-dev ships OpenMeshConfig.cmake with the targets
# OpenMeshCore and OpenMeshTools; else find_path/find_library).
find_package(OpenMesh CONFIG QUIET)
if(TARGET OpenMeshCore AND TARGET OpenMeshTools)
  set(PARE_OPENMESH_TARGETS OpenMeshTools OpenMeshCore)
else()
  find_path(OPENMESH_INCLUDE_DIR OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh)
  find_library(OPENMESH_CORE_LIBRARY OpenMeshCore)
  find_library(OPENMESH_TOOLS_LIBRARY OpenMeshTools)
  if(OPENMESH_INCLUDE_DIR AND OPENMESH_CORE_LIBRARY AND OPENMESH_TOOLS_LIBRARY)
    add_library(pare_bench_openmesh_core UNKNOWN IMPORTED)
    set_target_properties(pare_bench_openmesh_core PROPERTIES
      IMPORTED_LOCATION "${OPENMESH_CORE_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${OPENMESH_INCLUDE_DIR}")
    add_library(pare_bench_openmesh_tools UNKNOWN IMPORTED)
    set_target_properties(pare_bench_openmesh_tools PROPERTIES
      IMPORTED_LOCATION "${OPENMESH_TOOLS_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${OPENMESH_INCLUDE_DIR}"
      INTERFACE_LINK_LIBRARIES pare_bench_openmesh_core)
    set(PARE_OPENMESH_TARGETS pare_bench_openmesh_tools pare_bench_openmesh_core)
  endif()
endif()

if(PARE_OPENMESH_TARGETS)
  add_executable(openmesh_baseline baselines/openmesh_baseline.cpp)
  target_link_libraries(openmesh_baseline PRIVATE pare_io ${PARE_OPENMESH_TARGETS})
  message(STATUS "bench: openmesh_baseline enabled (${PARE_OPENMESH_TARGETS})")
else()
  message(STATUS "bench: OpenMesh not found, openmesh_baseline skipped (apt install libopenmesh-dev)")
endif()

# CGAL baseline (edge collapse, Lindstrom-Turk cost and placement), only when
# CGAL is installed (Debian: libcgal-dev, header-only, with CGALConfig.cmake).
# It is not in the test packages: the tests need nothing of it.
find_package(CGAL CONFIG QUIET)
if(TARGET CGAL::CGAL)
  add_executable(cgal_baseline baselines/cgal_baseline.cpp)
  target_link_libraries(cgal_baseline PRIVATE pare_io CGAL::CGAL)
  message(STATUS "bench: cgal_baseline enabled (CGAL ${CGAL_VERSION})")
else()
  message(STATUS "bench: CGAL not found, cgal_baseline skipped (apt install libcgal-dev)")
endif()
