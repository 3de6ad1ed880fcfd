# The program's own handling of terminating signals, a library so that its
# tests link it too.
add_library(pare_termination STATIC termination.cpp)
target_include_directories(pare_termination PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pare_termination PUBLIC pare_core)

add_executable(pare main.cpp commands.cpp compare_command.cpp serve_command.cpp client_commands.cpp)
target_link_libraries(pare PRIVATE pare_termination pare_server pare_pipeline pare_io pare_metrics pare_engine CLI11::CLI11
                                   nlohmann_json::nlohmann_json spdlog::spdlog)
# CLI11 is header-only and the heaviest include in the tree.
pare_precompile(pare <CLI/CLI.hpp> <nlohmann/json.hpp> <spdlog/spdlog.h>)
target_sources(pare PRIVATE extract_command.cpp demo_command.cpp volume_info.cpp option_checks.cpp weld_command.cpp)
target_link_libraries(pare PRIVATE pare_extract)
# The separate steps, and MPI behind `pare decimate --mpi` where Open MPI is installed.
target_sources(pare PRIVATE steps_command.cpp)
find_package(MPI COMPONENTS CXX QUIET)
if(MPI_CXX_FOUND)
  target_sources(pare PRIVATE mpi_decimate.cpp)
  target_link_libraries(pare PRIVATE MPI::MPI_CXX)
  target_compile_definitions(pare PRIVATE PARE_WITH_MPI=1)
else()
  message(STATUS "MPI not found: pare decimate --mpi is disabled")
  target_sources(pare PRIVATE mpi_missing.cpp)
endif()
