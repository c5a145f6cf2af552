# dmpc_module(<name> SOURCES ... DEPS ...) declares a module library with its public
# headers under <module>/include/dmpc/<module>/ and a namespaced alias dmpc::<name>.
function(dmpc_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
    -Wno-sign-conversion)
endfunction()
