# netsim: the broadcast medium over virtual time. Depends on core only; moves opaque bytes.
add_library(dmpc_netsim src/models.cpp src/path.cpp src/medium.cpp)
add_library(dmpc::netsim ALIAS dmpc_netsim)
target_include_directories(dmpc_netsim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dmpc_netsim PUBLIC dmpc::core)
dmpc_warnings(dmpc_netsim)
