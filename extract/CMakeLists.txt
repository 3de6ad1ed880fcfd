add_library(pare_extract STATIC
  src/components.cpp
  src/cube_table.cpp
  src/extract.cpp
  src/iso_names.cpp
  src/slices.cpp)
target_include_directories(pare_extract PUBLIC include PRIVATE src)
target_link_libraries(pare_extract PUBLIC pare_core PRIVATE TBB::tbb)
