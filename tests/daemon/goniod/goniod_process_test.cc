// goniod as a process over gonio-sim's instrument (home_on_start = false, so nothing moves):
// it makes its token (mode 0600), writes <state_dir>/endpoint once it listens, serves the
// API (status, a refused POST, the event stream), stops on SIGTERM with exit code 0 and
// removes the endpoint; a second start reuses the token.
#include "goniod_process.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <sys/stat.h>

#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <thread>

#include "test_env.h"

namespace gonio::api::testing {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;
using ::testing::MatchesRegex;

TEST(GoniodProcess, StartsServesAndStopsOnSigterm) {
  gonio::testing::SimProcess sim(gonio::testing::source_path("examples/ref4-sim.toml"));
  ASSERT_TRUE(sim.ready());
  gonio::testing::TempDir dir;
  const std::string state = dir.file("state");
  gonio::testing::write_file(dir.file("goniod.toml"),
                             "[daemon]\ninstrument = \"" + sim.client_config() +
                                 "\"\nstate_dir = \"" + state +
                                 "\"\nport = 0\nhome_on_start = false\nlog_level = \"debug\"\n");
  std::string token;
  {
    GoniodProcess goniod({"--config", dir.file("goniod.toml")}, state, dir.file("goniod.log"));
    ASSERT_TRUE(goniod.wait_ready()) << goniod.log();
    const std::string url = goniod.url();
    EXPECT_THAT(url, MatchesRegex("http://127\\.0\\.0\\.1:[0-9]+"));
    struct stat st {};
    ASSERT_EQ(::stat((state + "/token").c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u);
    token = gonio::testing::read_file(state + "/token");
    ASSERT_EQ(token.size(), 65u);
    token.pop_back();

    // The read token beside it: its own file, 0600 too, another token.
    ASSERT_EQ(::stat((state + "/read-token").c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u);
    std::string read_token = gonio::testing::read_file(state + "/read-token");
    ASSERT_EQ(read_token.size(), 65u);
    read_token.pop_back();
    EXPECT_NE(read_token, token);

    httplib::Client http(url);
    // Reads need a token too: none is 401, the read token reads.
    auto anonymous = http.Get("/api/v1/status");
    ASSERT_TRUE(anonymous) << goniod.log();
    EXPECT_EQ(anonymous->status, 401);
    http.set_bearer_token_auth(read_token);
    auto status = http.Get("/api/v1/status");
    ASSERT_TRUE(status) << goniod.log();
    EXPECT_EQ(status->status, 200);
    EXPECT_EQ(json::parse(status->body)["state"], "idle");
    // Nothing runs: a pause is refused by the engine, with the control token; with the read
    // token, 403.
    auto read_only = http.Post("/api/v1/pause", "{}", "application/json");
    ASSERT_TRUE(read_only) << goniod.log();
    EXPECT_EQ(read_only->status, 403);
    auto pause = http.Post("/api/v1/pause", {{"Authorization", "Bearer " + token}}, "{}",
                           "application/json");
    ASSERT_TRUE(pause);
    EXPECT_EQ(pause->status, 409) << pause->body;
    EXPECT_EQ(json::parse(pause->body)["error"]["code"], "not_ready");

    // A second daemon on the same state folder is refused, and leaves the first's endpoint.
    const auto second = gonio::testing::run_command(
        {gonio::testing::program_path("goniod"), "--config", dir.file("goniod.toml")});
    EXPECT_EQ(second.exit_code, 1) << second.out;
    EXPECT_THAT(second.out, HasSubstr("is in use by another goniod (pid " +
                                      std::to_string(goniod.pid()) + ")"));
    EXPECT_EQ(goniod.url(), url);
    EXPECT_EQ(http.Get("/api/v1/status")->status, 200);

    // An event stream open while the daemon stops ends with its final chunk.
    httplib::Client events(url);
    events.set_bearer_token_auth(read_token);
    std::mutex mutex;
    std::string text;
    std::thread reader([&] {
      auto r = events.Get("/api/v1/events", [&](const char* d, std::size_t n) {
        std::lock_guard lock(mutex);
        text.append(d, n);
        return true;
      });
      EXPECT_TRUE(r) << httplib::to_string(r.error());
    });
    EXPECT_TRUE(gonio::testing::wait_until(
        [&] {
          std::lock_guard lock(mutex);
          return text.find(": goniod events") != std::string::npos;
        },
        std::chrono::seconds(10)));
    EXPECT_EQ(goniod.stop(), 0) << goniod.log();
    reader.join();
    EXPECT_FALSE(std::filesystem::exists(state + "/endpoint"));
    const std::string log = goniod.log();
    EXPECT_THAT(log, HasSubstr("level=info event=ready url=" + url));
    EXPECT_THAT(log, HasSubstr("event=request method=GET path=/api/v1/status status=200 ms="));
    EXPECT_THAT(log, HasSubstr("event=unauthorized method=GET path=/api/v1/status"));
    EXPECT_THAT(log, HasSubstr("event=forbidden method=POST path=/api/v1/pause"));
    EXPECT_THAT(log, HasSubstr("event=stopping signal=SIGTERM"));
    EXPECT_THAT(log, HasSubstr("event=stopped"));
  }
  {
    GoniodProcess again({"--config", dir.file("goniod.toml")}, state, dir.file("again.log"));
    ASSERT_TRUE(again.wait_ready()) << again.log();
    EXPECT_EQ(gonio::testing::read_file(state + "/token"), token + "\n");
    EXPECT_EQ(again.stop(SIGINT), 0) << again.log();
  }
}

}  // namespace
}  // namespace gonio::api::testing
