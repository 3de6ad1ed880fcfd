add_library(pare_engine STATIC
  src/classify.cpp
  src/decimate.cpp
  src/retriangulate.cpp
  src/presets.cpp
  src/geometry.cpp)
target_include_directories(pare_engine PUBLIC include PRIVATE src)
target_link_libraries(pare_engine PUBLIC pare_core)
# note: GCC assumes by default that a floating-point operation may trap, and
# so will not compute both sides of a select; PreparedTriangle::closer's
# loop then does not vectorise. No result changes: nothing here reads the
# floating-point exception flags (clang's default is the same).
target_compile_options(pare_engine PRIVATE -fno-trapping-math)
