find_package(PkgConfig REQUIRED)
# GLOBAL: the server tests link it too.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)

add_library(pare_server STATIC
  src/access.cpp
  src/client.cpp
  src/daemon.cpp
  src/http_api.cpp
  src/job_manager.cpp
  src/job_record.cpp
  src/job_options.cpp
  src/spool.cpp
  src/util.cpp)
target_include_directories(pare_server PUBLIC include PRIVATE src)
# httplib's header warns under -Wpedantic; it is not ours to fix, so it comes in as a system header.
get_target_property(_httplib_includes PkgConfig::HTTPLIB INTERFACE_INCLUDE_DIRECTORIES)
if(_httplib_includes)
  target_include_directories(pare_server SYSTEM PRIVATE ${_httplib_includes})
endif()
target_link_libraries(pare_server PUBLIC pare_pipeline pare_io pare_core
                      PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json spdlog::spdlog)
pare_precompile(pare_server <nlohmann/json.hpp> <spdlog/spdlog.h>)
