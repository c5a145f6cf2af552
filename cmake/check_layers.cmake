# Layering check: run as  cmake -DROOT=<tree> -P check_layers.cmake
# Fails (non-zero exit) on any include that runs back up the layers. Every module states the
# dmpc modules it may include (its own included); any other `#include "dmpc/<module>/..."`
# is a violation, and so is a relative include that leaves the module (`../`). Third-party
# headers are checked per module as well. The layers, lowest first:
#
#   core                     std only
#   netsim                   core
#   agents                   core, netsim, proto (generated .pb.h), Eigen; Ipopt only in
#                            agents/src/ipopt_solver.cpp
#   eventlog                 core, SQLite (the log writer is its own target)
#   study/scenario           core, netsim, agents, proto
#   study/run                ... and scenario
#   study/sweep              ... and run, eventlog
#   study/replay             ... and run, eventlog
#   live                     core, netsim, agents, scenario, run, Boost.Asio; not the log
#                            writer, not sweep/replay, never the command
#   python                   core, netsim, agents, scenario, run, sweep, replay, eventlog;
#                            never the command (app/: its headers, CLI11) nor live
#   app                      everything but python (the command)
#
# Asio (boost/asio) is seen by live/ and app/ only; pybind11 and Python.h by python/ only,
# and nothing includes python/ (dmpc/python/ is in no other module's list).
cmake_minimum_required(VERSION 3.25)  # IN_LIST (policy CMP0057) in script mode
if(NOT DEFINED ROOT)
  message(FATAL_ERROR "check_layers: pass -DROOT=<source tree>")
endif()
set(violations "")

# layer(DIR ALLOWED_MODULES FORBIDDEN_REGEX WHY): every file under ROOT/DIR.
function(layer dir allowed forbidden why)
  file(GLOB_RECURSE files ${ROOT}/${dir}/*.hpp ${ROOT}/${dir}/*.h ${ROOT}/${dir}/*.cpp ${ROOT}/${dir}/*.cc)
  foreach(f IN LISTS files)
    file(RELATIVE_PATH rel ${ROOT} ${f})
    file(STRINGS ${f} lines REGEX "^[ \t]*#[ \t]*include")
    foreach(l IN LISTS lines)
      string(STRIP "${l}" l)
      if(l MATCHES "dmpc/([a-z_]+)/")
        if(NOT CMAKE_MATCH_1 IN_LIST allowed)
          string(REPLACE ";" ", " may "${allowed}")
          set(violations "${violations}\n  ${rel}: ${l}   (${dir} may include only: ${may})")
        endif()
      endif()
      if(l MATCHES "\\.\\./")
        set(violations "${violations}\n  ${rel}: ${l}   (no relative include out of the module)")
      endif()
      if(NOT forbidden STREQUAL "" AND l MATCHES "${forbidden}")
        set(violations "${violations}\n  ${rel}: ${l}   (${why})")
      endif()
    endforeach()
  endforeach()
  set(violations "${violations}" PARENT_SCOPE)
endfunction()

set(third_party "\\.pb\\.h|google/|Eigen|boost/|sqlite3|coin/")
layer(core "core" "${third_party}" "core is std only")
layer(netsim "core;netsim" "${third_party}" "netsim depends on core only")
layer(agents "core;netsim;agents" "sqlite3|boost/asio" "agents may not see SQLite or Asio")
layer(eventlog "core;eventlog" "\\.pb\\.h|google/|Eigen|boost/|coin/" "the log writer depends on core and SQLite only")
set(below_study "core;netsim;agents")
layer(study/scenario "${below_study};scenario" "boost/asio|sqlite3" "scenarios see neither Asio nor SQLite")
layer(study/run "${below_study};scenario;run" "boost/asio|sqlite3" "a run sees neither Asio nor SQLite (the log is a sink)")
layer(study/sweep "${below_study};scenario;run;sweep;eventlog" "boost/asio" "only live/ and app/ see Asio")
layer(study/replay "${below_study};scenario;run;replay;eventlog" "boost/asio" "only live/ and app/ see Asio")
layer(live "${below_study};scenario;run;live" "sqlite3|coin/" "the live runtime does not write the log itself")
layer(python "${below_study};scenario;run;sweep;replay;eventlog;python" "boost/asio|CLI/|commands/|command\\.hpp|run_outputs\\.hpp"
  "the Python module sits on the study libraries, never on the command (app/) nor live")
layer(app "${below_study};scenario;run;sweep;replay;eventlog;live;app" "pybind11|Python\\.h" "nothing includes the Python module")

# pybind11 and Python.h belong to python/ alone.
file(GLOB_RECURSE non_python_files ${ROOT}/core/* ${ROOT}/netsim/* ${ROOT}/agents/* ${ROOT}/eventlog/* ${ROOT}/study/*
  ${ROOT}/live/*)
foreach(f IN LISTS non_python_files)
  if(f MATCHES "\\.(hpp|h|cpp|cc)$")
    file(STRINGS ${f} lines REGEX "^[ \t]*#[ \t]*include.*(pybind11|Python\\.h)")
    foreach(l IN LISTS lines)
      string(STRIP "${l}" l)
      file(RELATIVE_PATH rel ${ROOT} ${f})
      set(violations "${violations}\n  ${rel}: ${l}   (only python/ sees pybind11 and Python.h)")
    endforeach()
  endif()
endforeach()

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
