// An ApiServer on a free loopback port over a FakeControl, and an httplib client for it.
#pragma once

#include <gtest/gtest.h>
#include <httplib.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "fake_control.h"
#include "gonio/api/server.h"
#include "gonio/api/token.h"

namespace gonio::api::testing {

class ServerTest : public ::testing::Test {
 public:
  // The body of a response as JSON (discarded when it is not JSON), its error's code and
  // message.
  static nlohmann::json body(const httplib::Result& r) {
    return r ? nlohmann::json::parse(r->body, nullptr, false) : nlohmann::json();
  }
  static std::string error_code(const httplib::Result& r) {
    const auto j = body(r);
    return j.is_object() && j.contains("error") ? j["error"].value("code", "") : "";
  }
  static std::string error_message(const httplib::Result& r) {
    const auto j = body(r);
    return j.is_object() && j.contains("error") ? j["error"].value("message", "") : "";
  }

 protected:
  explicit ServerTest(std::size_t event_capacity = 4096) : control_(event_capacity) {}

  // Starts the server with `options` (port and tokens are set here). http() sends the read
  // token unless a request gives its own Authorization (auth(): the control token).
  void start(ServerOptions options = {}) {
    options.listen = "127.0.0.1";
    options.port = 0;
    options.token = token_;
    options.read_token = read_token_;
    server_ = std::make_unique<ApiServer>(control_, options);
    auto started = server_->start();
    ASSERT_TRUE(started) << started.error().message;
    ASSERT_GT(server_->port(), 0);
    client_ = std::make_unique<httplib::Client>("127.0.0.1", server_->port());
    client_->set_read_timeout(std::chrono::seconds(20));
    client_->set_bearer_token_auth(read_token_);
  }
  void SetUp() override { start(); }

  httplib::Headers auth() const { return {{"Authorization", "Bearer " + token_}}; }
  httplib::Client& http() { return *client_; }

  std::string token_ = *generate_token();
  std::string read_token_ = *generate_token();
  FakeControl control_;
  std::unique_ptr<ApiServer> server_;
  std::unique_ptr<httplib::Client> client_;
};

}  // namespace gonio::api::testing
