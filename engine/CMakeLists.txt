add_library(pare_engine STATIC
  src/classify.cpp
  src/decimate.cpp
  src/retriangulate.cpp
  src/presets.cpp)
target_include_directories(pare_engine PUBLIC include PRIVATE src)
target_link_libraries(pare_engine PUBLIC pare_core)
