add_library(pare_core STATIC src/mesh.cpp)
target_include_directories(pare_core PUBLIC include)
