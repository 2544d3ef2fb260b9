# tbt-sim as the board behind tbt-bridge over CAN-over-UDP, and tbt-bridge against a board played
# by the test; then the chain up to tbt-interpreter.
tbt_add_process_test(tbt_bridge_process_test
                     SOURCES bridge_process_test.cpp bridge_fake_board_test.cpp
                             bridge_replay_test.cpp
                     LIBS tbt::robot tbt::can_transport tbt::bridge_topics)
target_compile_definitions(tbt_bridge_process_test PRIVATE TBT_BRIDGE_EXE="$<TARGET_FILE:tbt-bridge>")
target_include_directories(tbt_bridge_process_test PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")

tbt_add_process_test(tbt_bridge_chain_test SOURCES bridge_chain_test.cpp
                     LIBS tbt::robot tbt::bridge_topics)
target_compile_definitions(tbt_bridge_chain_test PRIVATE TBT_BRIDGE_EXE="$<TARGET_FILE:tbt-bridge>")
target_include_directories(tbt_bridge_chain_test PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
