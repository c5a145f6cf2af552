# app: the dmpcsim command, the only target that sees every module: one file per command
# under src/commands/. What the commands do lives in the study/ libraries (scenario, run,
# sweep, replay), which tests, live/ and the Python module use without the command.
find_package(CLI11 CONFIG QUIET)
if(NOT TARGET CLI11::CLI11)
  # NOTE: a CLI11 without its CMake package (header-only): use the header where it is.
  find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
  add_library(CLI11::CLI11 INTERFACE IMPORTED)
  target_include_directories(CLI11::CLI11 INTERFACE ${CLI11_INCLUDE_DIR})
endif()

# The git revision, for --version: written at every build (cmake/git_revision.cmake).
set(DMPC_GIT_REVISION_CPP ${CMAKE_CURRENT_BINARY_DIR}/git_revision.cpp)
add_custom_target(dmpc_git_revision
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${DMPC_GIT_REVISION_CPP} -P ${PROJECT_SOURCE_DIR}/cmake/git_revision.cmake
  BYPRODUCTS ${DMPC_GIT_REVISION_CPP}
  COMMENT "git revision for dmpcsim --version")
if(CMAKE_BUILD_TYPE)
  set(DMPC_BUILD_TYPE_NAME ${CMAKE_BUILD_TYPE})
else()
  set(DMPC_BUILD_TYPE_NAME "$<CONFIG>")
endif()

add_executable(dmpcsim src/main.cpp src/commands/common.cpp src/commands/run.cpp src/commands/replay.cpp
  src/commands/export.cpp src/commands/sweep.cpp src/commands/merge.cpp src/commands/report.cpp src/commands/live.cpp src/commands/live_spawn.cpp src/commands/traffic.cpp
  ${DMPC_GIT_REVISION_CPP})
add_dependencies(dmpcsim dmpc_git_revision)
target_link_libraries(dmpcsim PRIVATE dmpc::replay dmpc::sweep dmpc::run dmpc::scenario dmpc::eventlog dmpc::live CLI11::CLI11)
dmpc_warnings(dmpcsim)
target_compile_definitions(dmpcsim PRIVATE DMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}" DMPC_VERSION="${PROJECT_VERSION}"
  DMPC_BUILD_TYPE="${DMPC_BUILD_TYPE_NAME}")
# `cmake --install`: the command into bin/ (the Python module's sweep() runs it from there).
include(GNUInstallDirs)
install(TARGETS dmpcsim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
