# u3v: the protocol codecs (no I/O), and the control channel, stream receiver and socket
# transport against sim::U3vDevice over real SOCK_SEQPACKET sockets in a temporary folder,
# all in one process.
gonio_add_test(u3v_gencp_test SOURCES gencp_test.cc LABEL unit DEPS gonio::u3v)
gonio_add_test(u3v_stream_packets_test SOURCES stream_packets_test.cc LABEL unit DEPS gonio::u3v)
gonio_add_test(u3v_manifest_test SOURCES manifest_test.cc LABEL unit DEPS gonio::u3v)
gonio_add_test(u3v_socket_transport_test SOURCES socket_transport_test.cc LABEL unit
               DEPS gonio::u3v)
gonio_add_test(u3v_control_channel_test SOURCES control_channel_test.cc LABEL unit
               DEPS gonio::u3v gonio::sim PkgConfig::LIBZIP)
gonio_add_test(u3v_stream_receiver_test SOURCES stream_receiver_test.cc LABEL unit
               DEPS gonio::u3v gonio::sim)
