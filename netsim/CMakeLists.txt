# netsim: the broadcast medium over virtual time. Depends on core only; moves opaque bytes.
# src/phy/: the physical layer models (path loss, fading, OFDM timing, error rates,
# interference, the per-node reception state machine), std and core only.
add_library(dmpc_netsim src/models.cpp src/path.cpp src/radio.cpp src/medium.cpp src/traffic.cpp
  src/phy/path_loss.cpp src/phy/shadowing.cpp src/phy/fading.cpp src/phy/ofdm.cpp
  src/phy/error_rate.cpp src/phy/table_error_rate.cpp src/phy/error_rate_tables.cpp
  src/phy/interference.cpp src/phy/reception.cpp)
add_library(dmpc::netsim ALIAS dmpc_netsim)
target_include_directories(dmpc_netsim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dmpc_netsim PUBLIC dmpc::core)
dmpc_warnings(dmpc_netsim)
