# tests/firmware_host: robot host unit tests over the in-process bus (real SocketCAN runs in the VM).
dodont_test(mit_codec_test SOURCES mit_codec_test.cc LIBS dodont::host LABELS unit firmware_host)
dodont_test(candump_log_test SOURCES candump_log_test.cc LIBS dodont::host LABELS unit firmware_host)
dodont_test(can_transport_test SOURCES can_transport_test.cc LIBS dodont::host
            LABELS unit firmware_host)
dodont_test(profile_test SOURCES profile_test.cc LIBS dodont::host LABELS unit firmware_host)
dodont_test(limiter_test SOURCES limiter_test.cc LIBS dodont::host LABELS unit firmware_host)
dodont_test(bridge_test SOURCES bridge_test.cc LIBS dodont::host LABELS unit firmware_host)
dodont_test(setpoint_line_test SOURCES setpoint_line_test.cc LIBS dodont::host
            LABELS unit firmware_host)
dodont_test(dodont_bridge_cli_test SOURCES dodont_bridge_cli_test.cc LIBS dodont::host
            LABELS unit firmware_host)
add_dependencies(dodont_bridge_cli_test dodont-bridge)
