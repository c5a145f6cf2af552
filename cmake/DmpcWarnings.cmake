# dmpc_warnings(<target>): the project's warning flags for our own code.
function(dmpc_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
    -Wno-sign-conversion)
  # NOTE: GCC 12 reports a false -Wrestrict inside std::string operator+ when inlined
  # (GCC bug 105329); it is not about our code.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${target} PRIVATE -Wno-restrict)
  endif()
endfunction()
