add_library(pare_core STATIC src/errno_text.cpp src/kd_split.cpp src/mesh.cpp src/temp_files.cpp)
target_include_directories(pare_core PUBLIC include)
