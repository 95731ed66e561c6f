# Network tests (issue 4): protocol extensions, hostile peers, a fault-injection proxy, many clients.
# All on 127.0.0.1, bounded in count and time; no timing assertions.
add_library(lightwire_net_test_util STATIC net_test_util.cpp fault_proxy.cpp load_clients.cpp)
target_link_libraries(lightwire_net_test_util PUBLIC lightwire_server_core lightwire_client_net PRIVATE lightwire_warnings)

add_executable(net_test
  protocol_ext_test.cpp
  session_faults_test.cpp
  convergence_test.cpp
  compact_layout_test.cpp
)
target_link_libraries(net_test PRIVATE lightwire_net_test_util GTest::gtest_main lightwire_warnings)
gtest_discover_tests(net_test PROPERTIES LABELS "net" TIMEOUT 120)

# Tests with the real server binary: /metrics, 1000 clients and the server's memory.
add_executable(net_binary_test binary_test.cpp ${CMAKE_SOURCE_DIR}/tests/integration/process.cpp)
target_link_libraries(net_binary_test PRIVATE lightwire_net_test_util GTest::gtest_main lightwire_warnings)
target_compile_definitions(net_binary_test PRIVATE LW_SERVER_BIN="$<TARGET_FILE:lightwire-server>")
add_dependencies(net_binary_test lightwire-server lightwire-scenes)
gtest_discover_tests(net_binary_test PROPERTIES LABELS "net;integration" TIMEOUT 180)
