# app: the dmpcsim command, the only target that sees every module. Its logic is a library
# (dmpc::app) so that tests can drive scenarios without a subprocess; the command line
# (one file per command under src/commands/) is the executable.
find_package(CLI11 CONFIG QUIET)
if(NOT TARGET CLI11::CLI11)
  # NOTE: a CLI11 without its CMake package (header-only): use the header where it is.
  find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
  add_library(CLI11::CLI11 INTERFACE IMPORTED)
  target_include_directories(CLI11::CLI11 INTERFACE ${CLI11_INCLUDE_DIR})
endif()

add_library(dmpc_app
  src/scenario.cpp src/scenario_check.cpp src/scenario_convert.cpp src/scenario_network.cpp src/scenario_live.cpp src/placement.cpp
  src/runner.cpp src/wiring.cpp src/summary.cpp src/progress.cpp src/csv.cpp src/stats.cpp
  src/log_file.cpp src/run_info.cpp src/replay_verify.cpp src/replay_redrive.cpp src/replay_oracle.cpp src/replay_export.cpp
  src/sweep_dir.cpp src/sweep_plan.cpp src/sweep_pool.cpp src/sweep_results.cpp src/sweep_merge.cpp src/sweep_slurm.cpp)
add_library(dmpc::app ALIAS dmpc_app)
target_include_directories(dmpc_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dmpc_app PUBLIC dmpc::agents dmpc::netsim dmpc::proto dmpc::core dmpc::eventlog)
dmpc_warnings(dmpc_app)
target_compile_definitions(dmpc_app PRIVATE DMPC_VERSION="${PROJECT_VERSION}")

# The git revision, for --version: written at every build (app/cmake/git_revision.cmake).
set(DMPC_GIT_REVISION_CPP ${CMAKE_CURRENT_BINARY_DIR}/git_revision.cpp)
add_custom_target(dmpc_git_revision
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${DMPC_GIT_REVISION_CPP} -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/git_revision.cmake
  BYPRODUCTS ${DMPC_GIT_REVISION_CPP}
  COMMENT "git revision for dmpcsim --version")
if(CMAKE_BUILD_TYPE)
  set(DMPC_BUILD_TYPE_NAME ${CMAKE_BUILD_TYPE})
else()
  set(DMPC_BUILD_TYPE_NAME "$<CONFIG>")
endif()

add_executable(dmpcsim src/main.cpp src/commands/common.cpp src/commands/run.cpp src/commands/replay.cpp
  src/commands/export.cpp src/commands/sweep.cpp src/commands/merge.cpp src/commands/report.cpp src/commands/live.cpp src/commands/live_spawn.cpp
  ${DMPC_GIT_REVISION_CPP})
add_dependencies(dmpcsim dmpc_git_revision)
# dmpc::live (Asio) is defined after app (the top-level module list); a target name may be
# linked before it exists.
target_link_libraries(dmpcsim PRIVATE dmpc::app dmpc::live CLI11::CLI11)
dmpc_warnings(dmpcsim)
target_compile_definitions(dmpcsim PRIVATE DMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}" DMPC_VERSION="${PROJECT_VERSION}"
  DMPC_BUILD_TYPE="${DMPC_BUILD_TYPE_NAME}")
