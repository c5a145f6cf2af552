# fuzz/: one fuzz target per input that dmpcsim takes from outside (fuzz/README.md).
#   -DDMPC_FUZZ=ON (clang): fuzz_<target>, libFuzzer executables with ASan and UBSan;
#   otherwise: fuzz_<target>_replay, the same target under a plain main that runs the
#   seed corpus and every past finding (regressions/<target>/), registered as a ctest test.
set(DMPC_FUZZ_TARGETS scenario_text set_override sweep_file wire_receive eventlog_replay log_open traffic_workload)
set(test_names
  scenario_text "Fuzz.ScenarioTextSeedsAndPastFindingsAreAcceptedOrRefusedCleanly"
  set_override "Fuzz.SetOverrideSeedsAndPastFindingsAreAcceptedOrRefusedCleanly"
  sweep_file "Fuzz.SweepFileSeedsAndPastFindingsArePlannedOrRefusedCleanly"
  wire_receive "Fuzz.WireMessageSeedsAndPastFindingsNeverStopARobot"
  eventlog_replay "Fuzz.CorruptedEventLogSeedsAndPastFindingsFailWithAnErrorNamingTheLog"
  log_open "Fuzz.MutatedEventLogSeedsAndPastFindingsAreReadOrRefusedAsBadInput"
  traffic_workload "Fuzz.TrafficWorkloadSeedsAndPastFindingsAreRunOrRefusedCleanly")

foreach(t IN LISTS DMPC_FUZZ_TARGETS)
  if(DMPC_FUZZ)
    set(exe fuzz_${t})
    add_executable(${exe} ${t}.cpp)
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
  else()
    set(exe fuzz_${t}_replay)
    add_executable(${exe} ${t}.cpp standalone_main.cpp)
    list(FIND test_names ${t} i)
    math(EXPR i "${i} + 1")
    list(GET test_names ${i} test)
    add_test(NAME ${test} COMMAND ${exe} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    set_tests_properties(${test} PROPERTIES TIMEOUT 300)
  endif()
  target_link_libraries(${exe} PRIVATE dmpc::replay dmpc::sweep dmpc::run dmpc::scenario)
  target_compile_definitions(${exe} PRIVATE DMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  dmpc_warnings(${exe})
endforeach()
find_package(SQLite3 REQUIRED)
# log_open's mutations edit the log with SQL.
if(DMPC_FUZZ)
  target_link_libraries(fuzz_log_open PRIVATE SQLite::SQLite3)
else()
  target_link_libraries(fuzz_log_open_replay PRIVATE SQLite::SQLite3)
endif()

if(NOT DMPC_FUZZ)
  # The wire_receive seeds are real Envelopes; this tool writes them (only when asked for).
  add_executable(fuzz_make_wire_seeds EXCLUDE_FROM_ALL tools/make_wire_seeds.cpp)
  target_link_libraries(fuzz_make_wire_seeds PRIVATE dmpc::proto)
  dmpc_warnings(fuzz_make_wire_seeds)
endif()
