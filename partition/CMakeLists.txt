add_library(pare_partition STATIC
  src/chunks.cpp
  src/store.cpp)
target_include_directories(pare_partition PUBLIC include PRIVATE src)
target_link_libraries(pare_partition PUBLIC pare_core pare_engine PRIVATE TBB::tbb)
