# eventlog: the SQLite event-log writer. Depends on core and SQLite only.
find_package(SQLite3 REQUIRED)

# The schema lives in one .sql file; embed it as a C string literal.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/schema.sql schema_sql)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/schema.sql)
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/schema_sql.inc
  CONTENT "const char kSchemaSql[] = R\"dmpcsql(${schema_sql})dmpcsql\";\n" @ONLY)

execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  OUTPUT_VARIABLE dmpc_git_rev OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT dmpc_git_rev)
  set(dmpc_git_rev "unknown")
endif()

add_library(dmpc_eventlog
  src/sqlite.cpp
  src/writer.cpp
  src/codec.cpp
  src/pipe.cpp
  src/router.cpp
  src/row_buffers.cpp
  src/message_counts.cpp
  src/run_metadata.cpp
  src/replaceable.cpp
  src/spool.cpp)
add_library(dmpc::eventlog ALIAS dmpc_eventlog)
target_include_directories(dmpc_eventlog PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(dmpc_eventlog PUBLIC dmpc::core PRIVATE SQLite::SQLite3)
target_compile_definitions(dmpc_eventlog PRIVATE
  DMPC_VERSION="${PROJECT_VERSION}" DMPC_GIT_REVISION="${dmpc_git_rev}"
  DMPC_BUILD_TYPE="${CMAKE_BUILD_TYPE}" DMPC_COMPILER="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
dmpc_warnings(dmpc_eventlog)
