cmake_minimum_required(VERSION 3.25)
project(dmpcsim VERSION 0.1.0 LANGUAGES CXX)

# The whole project is C++20 (coroutines); no compiler extensions so that code stays portable.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DMPC_BUILD_TESTS "Build the GoogleTest suites" ON)
option(DMPC_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(DMPC_SANITIZE "Build with -fsanitize=address,undefined" OFF)
option(DMPC_FUZZ "Build the libFuzzer targets of fuzz/ (clang only; implies DMPC_SANITIZE)" OFF)
option(DMPC_FUZZ_ASAN "With DMPC_FUZZ: ASan + UBSan (OFF: UBSan only, a faster fuzz build)" ON)
option(DMPC_BUILD_PYTHON "Build the Python module dmpcsim (python/) when Python 3 and pybind11 are found" ON)

# The sanitizer ignore list of every clang sanitizer build (added below; the file says why).
set(DMPC_SANITIZE_IGNORELIST ${CMAKE_CURRENT_SOURCE_DIR}/cmake/sanitize-ignorelist.txt)

# ccache when present: several build trees (Release, sanitizers, clang, worktrees) share one
# cache. CCACHE_BASEDIR makes paths inside the source tree relative, so that two checkouts
# at different paths hit the same entries.
find_program(DMPC_CCACHE ccache)
if(DMPC_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(dmpc_ccache_env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR})
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    # Debian's ccache (4.7) hashes the file named by -fsanitize-blacklist= but not by its new
    # spelling -fsanitize-ignorelist=: without this, an edited list would be served old objects.
    list(APPEND dmpc_ccache_env CCACHE_EXTRAFILES=${DMPC_SANITIZE_IGNORELIST})
  endif()
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env ${dmpc_ccache_env} ${DMPC_CCACHE})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(DmpcWarnings)

if(DMPC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DMPC_FUZZ needs clang with libFuzzer: CC=clang CXX=clang++ cmake -DDMPC_FUZZ=ON ...")
  endif()
  # Coverage instrumentation for every library; the fuzz executables add -fsanitize=fuzzer
  # (libFuzzer's main) themselves (fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link)
  if(DMPC_FUZZ_ASAN)
    set(DMPC_SANITIZE ON)
  else()
    # The throughput build (fuzz/run-campaign, wire_receive): UBSan without ASan.
    add_compile_options(-fsanitize=undefined -fno-sanitize=function -fno-sanitize-recover=all)
    add_link_options(-fsanitize=undefined -fno-sanitize=function)
  endif()
endif()

if(DMPC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    # NOTE: clang's -fsanitize=function (part of "undefined") reports every coroutine
    # resumption through std::coroutine_handle as a call through a function pointer of the
    # wrong type; it is not about our code.
    add_compile_options(-fno-sanitize=function)
    add_link_options(-fno-sanitize=function)
  endif()
endif()
# Every clang sanitizer build (DMPC_SANITIZE, and both fuzz builds): Eigen's own functions
# uninstrumented, our code that calls them instrumented; the list says why (gcc has no such
# list, so a gcc sanitizer build instruments Eigen too).
if((DMPC_SANITIZE OR DMPC_FUZZ) AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  add_compile_options(-fsanitize-ignorelist=${DMPC_SANITIZE_IGNORELIST})
endif()

# The Python module (python/) links the libraries into a shared object, so that every
# library is then compiled position-independent (-fPIC), the command's too: one build of
# each object, the same machine code behind `dmpcsim run` and `dmpcsim.run()`.
# -fno-semantic-interposition keeps -fPIC from blocking inlining within a library.
if(DMPC_BUILD_PYTHON AND NOT DMPC_FUZZ)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)  # Debian's, whose python3-dev and pybind11 these are
  endif()
  find_package(Python3 3.9 COMPONENTS Interpreter Development.Module)
  if(Python3_FOUND)
    find_package(pybind11 2.6 CONFIG)
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    set(DMPC_PYTHON ON)
    set(CMAKE_POSITION_INDEPENDENT_CODE ON)
    if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
      add_compile_options(-fno-semantic-interposition)
    endif()
  else()
    message(WARNING "Python 3 development files or pybind11 not found: the Python module is not built (cmake/setup-debian.sh installs them)")
  endif()
endif()

# Modules, lowest first. Each is a library target with a dmpc:: alias.
foreach(module core netsim proto agents eventlog study live app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()

# The Python module: on the study libraries (scenario, run, replay), never on app/.
if(DMPC_PYTHON)
  add_subdirectory(python)
endif()

if(DMPC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# fuzz/: with DMPC_FUZZ the libFuzzer executables; otherwise (tests on) each target's
# corpus and regressions replayed by a plain main, as ctest tests.
if(DMPC_FUZZ OR DMPC_BUILD_TESTS)
  add_subdirectory(fuzz)
endif()
if(DMPC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
