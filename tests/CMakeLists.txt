find_package(GTest REQUIRED)
include(GoogleTest)

# One test binary per module; each module's tests live in tests/<module>/.
function(pare_module_tests module)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(test_${module} ${sources})
  target_link_libraries(test_${module} PRIVATE ${ARGN} GTest::gtest_main)
  target_include_directories(test_${module} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(test_${module} PRIVATE PARE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
                                                    PARE_BINARY="$<TARGET_FILE:pare>")
  gtest_discover_tests(test_${module} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

add_library(pare_testutil STATIC common/shapes.cpp)
target_include_directories(pare_testutil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pare_testutil PUBLIC pare_core)

pare_module_tests(engine pare_engine pare_metrics pare_io pare_testutil)
pare_module_tests(io pare_io pare_metrics pare_testutil)
pare_module_tests(metrics pare_metrics pare_io pare_testutil)
pare_module_tests(partition pare_partition pare_metrics pare_io pare_testutil)
pare_module_tests(cli pare_io pare_metrics pare_testutil)
# The chunk stages are internal to partition; their tests reach in.
if(TARGET test_partition)
  target_include_directories(test_partition PRIVATE ${PROJECT_SOURCE_DIR}/partition/src)
endif()
