# app: the dmpcsim command, the only target that sees every module. Its logic is a library
# (dmpc::app) so that tests can drive scenarios without a subprocess.
add_library(dmpc_app src/scenario.cpp src/scenario_check.cpp src/scenario_convert.cpp src/scenario_network.cpp src/placement.cpp src/runner.cpp src/replay.cpp src/stats.cpp src/sweep.cpp)
add_library(dmpc::app ALIAS dmpc_app)
target_include_directories(dmpc_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dmpc_app PUBLIC dmpc::agents dmpc::netsim dmpc::proto dmpc::core dmpc::eventlog)
dmpc_warnings(dmpc_app)

add_executable(dmpcsim src/main.cpp)
target_link_libraries(dmpcsim PRIVATE dmpc::app)
dmpc_warnings(dmpcsim)
target_compile_definitions(dmpc_app PRIVATE DMPC_VERSION="${PROJECT_VERSION}")
target_compile_definitions(dmpcsim PRIVATE DMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
