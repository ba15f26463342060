# goniod's HTTP API and its client.

# The client (api/client*.h, gonioctl): a fake goniod answering as docs/api.md says, shared
# with the gonioctl tests.
add_library(client_fake_daemon STATIC client_fake_daemon.cc)
target_include_directories(client_fake_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(client_fake_daemon PUBLIC gonio::testing PkgConfig::HTTPLIB
                                                nlohmann_json::nlohmann_json GTest::gtest
                                         PRIVATE gonio_build_flags)
gonio_add_test(api_client_sse_test SOURCES client_sse_test.cc LABEL unit DEPS gonio::api_client)
gonio_add_test(api_client_discovery_test SOURCES client_discovery_test.cc LABEL unit
               DEPS gonio::api_client)
gonio_add_test(api_client_wait_test SOURCES client_wait_test.cc LABEL unit DEPS gonio::api_client)
gonio_add_test(api_client_http_test SOURCES client_http_test.cc LABEL unit
               DEPS gonio::api_client client_fake_daemon)
# The server side: token, JSON, the server over loopback TCP against a FakeControl (and a
# real store file).
gonio_add_test(api_token_test SOURCES token_test.cc LABEL unit DEPS gonio::api fmt::fmt)
gonio_add_test(api_json_test SOURCES api_json_test.cc LABEL unit DEPS gonio::api)
gonio_add_test(api_server_test SOURCES server_test.cc LABEL unit
               DEPS gonio::api PkgConfig::HTTPLIB fmt::fmt)
gonio_add_test(api_server_events_test SOURCES server_events_test.cc LABEL unit
               DEPS gonio::api PkgConfig::HTTPLIB fmt::fmt)
gonio_add_test(api_server_runs_test SOURCES server_runs_test.cc LABEL unit
               DEPS gonio::api gonio::store gonio::fit PkgConfig::HTTPLIB fmt::fmt)
add_dependencies(api_server_runs_test gonio-fit)
# examples/nginx/goniod.conf in front of the server: Debian's nginx over TLS on loopback, with
# a certificate the test makes (a process of its own: label sim, with the others that start
# programs).
gonio_add_test(api_tls_proxy_test SOURCES tls_proxy_test.cc LABEL sim
               DEPS gonio::api gonio::api_client client_fake_daemon PkgConfig::HTTPLIB fmt::fmt)
