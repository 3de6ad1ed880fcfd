# The job: read -> first pass -> seam pass -> write -> measure, over partition
# and io; its one option table; the report; volume inputs; the separate
# (cluster) steps.
add_library(pare_pipeline STATIC
  src/job.cpp
  src/options.cpp
  src/parameters.cpp
  src/read.cpp
  src/report.cpp
  src/steps.cpp
  src/volume.cpp)
target_include_directories(pare_pipeline PUBLIC include PRIVATE src)
target_link_libraries(pare_pipeline PUBLIC pare_core pare_engine pare_io pare_extract pare_partition
                      PRIVATE pare_metrics TBB::tbb nlohmann_json::nlohmann_json)
pare_precompile(pare_pipeline <nlohmann/json.hpp>)
