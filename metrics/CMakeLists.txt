add_library(pare_metrics STATIC
  src/topology.cpp
  src/bvh.cpp
  src/compare.cpp
  src/report.cpp
  src/error_map.cpp)
target_include_directories(pare_metrics PUBLIC include PRIVATE src)
target_link_libraries(pare_metrics PUBLIC pare_core PRIVATE TBB::tbb nlohmann_json::nlohmann_json)
