add_executable(pare main.cpp commands.cpp compare_command.cpp)
target_link_libraries(pare PRIVATE pare_partition pare_io pare_metrics pare_engine CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog)
