# proto: the .proto schemas, compiled into one library (wire messages, scenarios, sweeps and
# the run summary).
find_package(Protobuf REQUIRED)
protobuf_generate_cpp(PROTO_SRCS PROTO_HDRS wire.proto scenario.proto sweep.proto summary.proto)
add_library(dmpc_proto ${PROTO_SRCS} ${PROTO_HDRS})
add_library(dmpc::proto ALIAS dmpc_proto)
target_include_directories(dmpc_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(dmpc_proto PUBLIC protobuf::libprotobuf)
