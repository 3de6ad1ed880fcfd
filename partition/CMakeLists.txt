add_library(pare_partition STATIC
  src/chunks.cpp
  src/pipeline.cpp
  src/steps.cpp
  src/store.cpp)
target_link_libraries(pare_partition PRIVATE nlohmann_json::nlohmann_json)
target_include_directories(pare_partition PUBLIC include PRIVATE src)
target_link_libraries(pare_partition PUBLIC pare_core pare_engine pare_io pare_metrics PRIVATE pare_extract TBB::tbb spdlog::spdlog)
