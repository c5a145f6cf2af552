# live: the live runtime (dmpcsim live). Robots on real UDP sockets in real time, with
# Boost.Asio (header-only) doing the waiting and the I/O. Only the command (and the tests)
# link it; no module below sees Asio (cmake/check_layers.cmake).
find_package(Boost 1.71 REQUIRED CONFIG COMPONENTS headers)
find_package(Threads REQUIRED)

add_library(dmpc_live src/udp_transport.cpp src/runtime.cpp src/summary_live.cpp src/team_part.cpp)
add_library(dmpc::live ALIAS dmpc_live)
target_include_directories(dmpc_live PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dmpc_live PUBLIC dmpc::run dmpc::scenario dmpc::agents dmpc::netsim dmpc::proto dmpc::core Boost::headers Threads::Threads)
# Asio's headers: no deprecated interfaces, our warnings for our code.
target_compile_definitions(dmpc_live PUBLIC BOOST_ASIO_NO_DEPRECATED)
dmpc_warnings(dmpc_live)
