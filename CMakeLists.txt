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

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(DmpcWarnings)

if(DMPC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

# Modules, lowest first. Each is a library target with a dmpc:: alias.
foreach(module core netsim proto agents eventlog app live)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()

if(DMPC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DMPC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
