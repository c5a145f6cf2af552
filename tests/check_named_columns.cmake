# Columns by name (issue #29): no C++ source outside the SQLite wrapper reads a result
# column by its position (get_int(3), is_null(0), ...), which a column added to a SELECT
# silently shifts; Statement::get_int("name") maps names once per statement. The
# positional forms stay for code that walks every column with a variable index.
# Usage: cmake -DROOT=<dir> -P check_named_columns.cmake. tests/ is not scanned: its
# own fixtures read rows positionally on purpose (and predate the named form).
file(GLOB_RECURSE sources RELATIVE ${ROOT} ${ROOT}/*.cpp ${ROOT}/*.hpp)
set(found "")
foreach(f IN LISTS sources)
  if(f MATCHES "^(build[^/]*|tests|analysis)/" OR f STREQUAL "eventlog/src/sqlite.cpp")
    continue()
  endif()
  file(STRINGS ${ROOT}/${f} lines)
  set(n 0)
  foreach(line IN LISTS lines)
    math(EXPR n "${n} + 1")
    if(line MATCHES "(get_int|get_double|get_text|is_null)\\( *[0-9]")
      string(APPEND found "  ${f}:${n}: ${line}\n")
    endif()
  endforeach()
endforeach()
if(found)
  message(FATAL_ERROR "columns read by position (read them by name: Statement::get_int(\"column\")):\n${found}")
endif()
