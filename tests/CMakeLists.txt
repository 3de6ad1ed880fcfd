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
  pare_precompile(test_${module} <gtest/gtest.h> <algorithm> <cmath> <filesystem> <fstream> <string> <vector>)
  gtest_discover_tests(test_${module} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

add_library(pare_testutil STATIC common/shapes.cpp)
target_include_directories(pare_testutil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pare_testutil PUBLIC pare_core)
# DICOM series for the tests, written by GDCM's own writer (no committed binaries).
find_package(GDCM CONFIG REQUIRED)
add_library(pare_test_dicom STATIC common/dicom_series.cpp)
target_include_directories(pare_test_dicom PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pare_test_dicom PUBLIC pare_core PRIVATE gdcmMSFF)

pare_module_tests(engine pare_engine pare_metrics pare_io pare_testutil)
pare_module_tests(io pare_io pare_metrics pare_testutil pare_test_dicom)
pare_module_tests(metrics pare_metrics pare_io pare_testutil)
pare_module_tests(partition pare_partition pare_metrics pare_io pare_testutil)
pare_module_tests(pipeline pare_pipeline pare_metrics pare_io pare_testutil)
pare_module_tests(cli pare_termination pare_io pare_metrics pare_testutil nlohmann_json::nlohmann_json)
pare_module_tests(extract pare_extract pare_pipeline pare_io pare_metrics pare_testutil pare_test_dicom)
pare_module_tests(server pare_server pare_pipeline pare_io pare_testutil pare_test_dicom PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
# The heap test reads the engine's private heap.
if(TARGET test_engine)
  target_include_directories(test_engine PRIVATE ${PROJECT_SOURCE_DIR}/engine/src)
endif()
# The io tests write .nii.gz and gzip NRRD files with zlib.
if(TARGET test_io)
  target_link_libraries(test_io PRIVATE ZLIB::ZLIB)
  # The DICOM isolation tests drive io's internal worker process (io/src/isolated.h).
  target_include_directories(test_io PRIVATE ${PROJECT_SOURCE_DIR}/io/src)
endif()

# The case table is internal to extract; extract/src/cube_table.h is its
# documented internal header, for these tests only.
if(TARGET test_extract)
  target_include_directories(test_extract PRIVATE ${PROJECT_SOURCE_DIR}/extract/src)
endif()

# The .glb in the tools a viewer uses: the Khronos glTF validator, then three.js
# (GLTFLoader + DRACOLoader) in headless Chromium, with a screenshot left in
# tests/browser/ of the build dir. Node modules come from tests/browser's
# package-lock.json (scripts/test.sh runs `npm ci` there before ctest).
find_program(PARE_NODE node)
if(PARE_NODE)
  add_test(NAME browser.glb_three_chromium
           COMMAND ${PARE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/glb_browser_test.mjs
                   --pare $<TARGET_FILE:pare> --out ${CMAKE_CURRENT_BINARY_DIR}/browser)
  set_tests_properties(browser.glb_three_chromium PROPERTIES TIMEOUT 300)
  # The daemon's page: token URL, upload through the form, progress, viewer, error map, download.
  add_test(NAME browser.page_chromium
           COMMAND ${PARE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/page_browser_test.mjs
                   --pare $<TARGET_FILE:pare> --out ${CMAKE_CURRENT_BINARY_DIR}/browser)
  set_tests_properties(browser.page_chromium PROPERTIES TIMEOUT 600)
else()
  message(STATUS "tests: node not found, the browser .glb test is not registered")
endif()

# The daemon's access rules are internal to server; server/src/access.h is
# their documented internal header, for these tests only.
if(TARGET test_server)
  target_include_directories(test_server PRIVATE ${PROJECT_SOURCE_DIR}/server/src)
endif()
