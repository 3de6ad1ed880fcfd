find_package(PkgConfig REQUIRED)
# GLOBAL: the server tests link it too.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)

add_library(pare_server STATIC
  src/access.cpp
  src/client.cpp
  src/daemon.cpp
  src/front.cpp
  src/input_check.cpp
  src/http_api.cpp
  src/job_manager.cpp
  src/job_record.cpp
  src/job_options.cpp
  src/page.cpp
  src/spool.cpp
  src/util.cpp)
target_include_directories(pare_server PUBLIC include PRIVATE src)
# httplib's header warns under -Wpedantic; it is not ours to fix, so it comes in as a system header.
get_target_property(_httplib_includes PkgConfig::HTTPLIB INTERFACE_INCLUDE_DIRECTORIES)
if(_httplib_includes)
  target_include_directories(pare_server SYSTEM PRIVATE ${_httplib_includes})
endif()
target_link_libraries(pare_server PUBLIC pare_pipeline pare_io pare_core
                      PRIVATE pare_metrics PkgConfig::HTTPLIB nlohmann_json::nlohmann_json spdlog::spdlog)
pare_precompile(pare_server <nlohmann/json.hpp> <spdlog/spdlog.h>)

# The page's files beside the binary's directory (BUILD/web; the daemon looks
# for BINDIR/../web and BINDIR/../share/pare/web): server/web/ as it is, and
# the few files of three.js the page imports, from server/web/node_modules
# (`npm ci` there, pinned by package-lock.json). Runs every build: it copies
# only what changed, and says so when the modules are missing.
add_custom_target(pare_web ALL
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/web -DDST=${PROJECT_BINARY_DIR}/web
          -P ${CMAKE_CURRENT_SOURCE_DIR}/web/copy_web.cmake
  COMMENT "The page's files into ${PROJECT_BINARY_DIR}/web"
  VERBATIM)
add_dependencies(pare_server pare_web)
