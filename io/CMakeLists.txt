add_library(pare_io STATIC
  src/atomic_file.cpp
  src/mesh_io.cpp
  src/mesh_stream.cpp
  src/obj.cpp
  src/ply.cpp
  src/stl.cpp)
target_include_directories(pare_io PUBLIC include PRIVATE src)
target_link_libraries(pare_io PUBLIC pare_core)
