# goniod's HTTP API and its client.

# The server side (owner: the API): configuration, token, JSON, the server over loopback TCP
# against a FakeControl (and a real store file), goniod as a program.
gonio_add_test(api_daemon_config_test SOURCES daemon_config_test.cc LABEL unit DEPS gonio::api)
gonio_add_test(api_token_test SOURCES token_test.cc LABEL unit DEPS gonio::api fmt::fmt)
gonio_add_test(api_json_test SOURCES api_json_test.cc LABEL unit DEPS gonio::api)
gonio_add_test(api_server_test SOURCES server_test.cc LABEL unit
               DEPS gonio::api PkgConfig::HTTPLIB fmt::fmt)
gonio_add_test(api_server_events_test SOURCES server_events_test.cc LABEL unit
               DEPS gonio::api PkgConfig::HTTPLIB fmt::fmt)
gonio_add_test(api_server_runs_test SOURCES server_runs_test.cc LABEL unit
               DEPS gonio::api gonio::store gonio::brdf PkgConfig::HTTPLIB fmt::fmt)
add_dependencies(api_server_runs_test gonio-fit)
gonio_add_test(api_fit_result_test SOURCES fit_result_test.cc LABEL unit DEPS gonio::brdf)
add_dependencies(api_fit_result_test gonio-fit)
gonio_add_test(api_goniod_test SOURCES goniod_test.cc LABEL unit DEPS gonio::common)
add_dependencies(api_goniod_test goniod)
gonio_add_test(api_goniod_process_test SOURCES goniod_process_test.cc LABEL sim
               DEPS gonio::common PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
add_dependencies(api_goniod_process_test goniod gonio-sim)
gonio_add_test(api_nightly_sweep_test SOURCES nightly_sweep_test.cc LABEL unit DEPS gonio::common)
