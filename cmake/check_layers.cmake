# Layering check: run as  cmake -DROOT=<tree> -P check_layers.cmake
# Fails (non-zero exit) if a module includes a module above it:
#   core     std only: no other dmpc module, no generated protobuf, no third-party library
#   netsim   core only: no agents, no proto / protobuf, no Eigen
#   agents   core, netsim, proto, Eigen; Ipopt only in agents/src/ipopt_solver.cpp
#   eventlog core and SQLite only
#   app      no live runtime and no Asio (only the live module and the command see Asio)
#   live     core, netsim, proto, agents, app, Boost.Asio; not the log writer's internals
if(NOT DEFINED ROOT)
  message(FATAL_ERROR "check_layers: pass -DROOT=<source tree>")
endif()
set(violations "")
function(scan module forbidden_regex why)
  file(GLOB_RECURSE files ${ROOT}/${module}/*.hpp ${ROOT}/${module}/*.h ${ROOT}/${module}/*.cpp ${ROOT}/${module}/*.cc)
  foreach(f IN LISTS files)
    file(STRINGS ${f} lines REGEX "^[ \t]*#[ \t]*include")
    foreach(l IN LISTS lines)
      if(l MATCHES "${forbidden_regex}")
        file(RELATIVE_PATH rel ${ROOT} ${f})
        string(STRIP "${l}" l)
        set(violations "${violations}\n  ${rel}: ${l}   (${why})")
      endif()
    endforeach()
  endforeach()
  set(violations "${violations}" PARENT_SCOPE)
endfunction()

scan(core "dmpc/(netsim|agents|eventlog|app|proto)/|\\.pb\\.h|google/|Eigen|boost/|sqlite3|coin/|\\.\\./" "core is std only")
scan(netsim "dmpc/(agents|eventlog|app|proto|live)/|\\.pb\\.h|google/|Eigen|boost/|coin/|sqlite3|\\.\\./" "netsim depends on core only")
scan(agents "dmpc/(eventlog|app|live)/|sqlite3|boost/asio|\\.\\./" "agents may not see the log writer or the command")
scan(eventlog "dmpc/(netsim|agents|app|live)/|\\.pb\\.h|google/|Eigen|coin/|\\.\\./" "the log writer depends on core and SQLite only")
scan(app/include "dmpc/live/|boost/asio" "only the live module and the command see Asio")
file(GLOB app_lib_sources ${ROOT}/app/src/*.cpp ${ROOT}/app/src/*.hpp)
foreach(f IN LISTS app_lib_sources)
  file(STRINGS ${f} lines REGEX "^[ \t]*#[ \t]*include.*(dmpc/live/|boost/asio)")
  if(lines)
    file(RELATIVE_PATH rel ${ROOT} ${f})
    set(violations "${violations}\n  ${rel}: includes the live runtime or Asio (only live/ and app/src/commands/ may)")
  endif()
endforeach()
scan(live "dmpc/eventlog/|sqlite3|coin/|\\.\\./" "the live runtime does not write the log itself")

# Ipopt is private to exactly one translation unit of agents.
file(GLOB_RECURSE agent_files ${ROOT}/agents/*.hpp ${ROOT}/agents/*.cpp)
foreach(f IN LISTS agent_files)
  get_filename_component(name ${f} NAME)
  if(NOT name STREQUAL "ipopt_solver.cpp")
    file(STRINGS ${f} lines REGEX "^[ \t]*#[ \t]*include.*(coin/|Ipopt|IpTNLP)")
    if(lines)
      file(RELATIVE_PATH rel ${ROOT} ${f})
      set(violations "${violations}\n  ${rel}: includes Ipopt (only agents/src/ipopt_solver.cpp may)")
    endif()
  endif()
endforeach()

if(violations)
  message(FATAL_ERROR "layering violations in ${ROOT}:${violations}")
endif()
message(STATUS "layering OK: ${ROOT}")
