# app: the dmpcsim command, the only target that sees every module. Its logic is a library
# (dmpc::app) so that tests can drive scenarios without a subprocess.
add_library(dmpc_app src/scenario.cpp src/runner.cpp)
add_library(dmpc::app ALIAS dmpc_app)
target_include_directories(dmpc_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dmpc_app PUBLIC dmpc::agents dmpc::netsim dmpc::proto dmpc::core)
dmpc_warnings(dmpc_app)

add_executable(dmpcsim src/main.cpp)
target_link_libraries(dmpcsim PRIVATE dmpc::app)
dmpc_warnings(dmpcsim)
# NOTE: GCC 12 reports a false -Wrestrict inside std::string operator+ when inlined
# (GCC bug 105329); it is not about our code.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(dmpc_app PRIVATE -Wno-restrict)
endif()
