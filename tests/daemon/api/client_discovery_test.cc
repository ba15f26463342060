// Where api::Client finds the daemon and its token (api/client.h): --url, the state dir's
// endpoint and token files, $GONIOD_STATE_DIR; and what it says when they are missing or
// malformed.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdlib>
#include <string>

#include "gonio/api/client.h"
#include "test_env.h"

namespace {

using gonio::ErrorCode;
using gonio::api::Client;
using gonio::api::ClientOptions;
using gonio::testing::TempDir;
using gonio::testing::write_file;

const std::string kToken = "00112233445566778899aabbccddeeff00112233445566778899AABBCCDDEEFF";

TEST(ClientDiscovery, BaseUrls) {
  const std::pair<const char*, const char*> good[] = {
      {"http://127.0.0.1:8470", "http://127.0.0.1:8470"},
      {"http://127.0.0.1:8470/", "http://127.0.0.1:8470"},
      {"http://localhost", "http://localhost"},
      {"http://[::1]:8470", "http://[::1]:8470"},
      {"http://lab-pc.local:1", "http://lab-pc.local:1"},
      {"http://h:65535", "http://h:65535"},
      {"https://lab-gonio.example.org", "https://lab-gonio.example.org"},
      {"https://lab-gonio.example.org:8443/", "https://lab-gonio.example.org:8443"},
  };
  for (const auto& [in, out] : good) {
    auto url = gonio::api::parse_base_url(in, "--url");
    ASSERT_TRUE(url) << in << ": " << url.error().message;
    EXPECT_EQ(*url, out);
  }
  const std::pair<const char*, const char*> bad[] = {
      {"ftp://127.0.0.1:8470",
       "not an address of the form http://HOST:PORT or https://HOST[:PORT]"},
      {"127.0.0.1:8470", "not an address of the form http://HOST:PORT or https://HOST[:PORT]"},
      {"https://lab/api", "only http://HOST:PORT, without a path"},
      {"http://127.0.0.1:0", "port \"0\" must be a number in [1, 65535]"},
      {"http://127.0.0.1:65536", "port \"65536\" must be a number in [1, 65535]"},
      {"http://127.0.0.1:84x0", "port \"84x0\" must be a number in [1, 65535]"},
      {"http://127.0.0.1:8470/api/v1", "only http://HOST:PORT, without a path"},
      {"http://127.0.0.1:8470?x=1", "only http://HOST:PORT, without a path"},
      {"http://:8470", "no host"},
      {"http://[::1", "a malformed [IPv6] host"},
  };
  for (const auto& [in, why] : bad) {
    auto url = gonio::api::parse_base_url(in, "--url");
    ASSERT_FALSE(url) << in;
    EXPECT_EQ(url.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(url.error().message, std::string("--url: \"") + in + "\": " + why);
  }
}

TEST(ClientDiscovery, StateDirFromOptionsThenEnvironmentThenDefault) {
  ClientOptions options;
  ::unsetenv("GONIOD_STATE_DIR");
  EXPECT_EQ(gonio::api::state_dir_of(options), "/var/lib/goniod");
  ::setenv("GONIOD_STATE_DIR", "/srv/goniod-lab2", 1);
  EXPECT_EQ(gonio::api::state_dir_of(options), "/srv/goniod-lab2");
  options.state_dir = "/tmp/mine";
  EXPECT_EQ(gonio::api::state_dir_of(options), "/tmp/mine");
  ::setenv("GONIOD_STATE_DIR", "", 1);  // empty counts as unset
  options.state_dir.clear();
  EXPECT_EQ(gonio::api::state_dir_of(options), "/var/lib/goniod");
  ::unsetenv("GONIOD_STATE_DIR");
}

TEST(ClientDiscovery, EndpointFile) {
  TempDir dir;
  write_file(dir.file("endpoint"), "http://127.0.0.1:38211\n");
  auto url = gonio::api::read_endpoint(dir.path());
  ASSERT_TRUE(url) << url.error().message;
  EXPECT_EQ(*url, "http://127.0.0.1:38211");

  ClientOptions options;
  options.state_dir = dir.path();
  auto from_client = Client(options).url();
  ASSERT_TRUE(from_client);
  EXPECT_EQ(*from_client, "http://127.0.0.1:38211");
  // --url wins over the state dir.
  options.url = "http://127.0.0.2:9000/";
  EXPECT_EQ(*Client(options).url(), "http://127.0.0.2:9000");
}

TEST(ClientDiscovery, EndpointMissingEmptyOrMalformed) {
  TempDir dir;
  auto missing = gonio::api::read_endpoint(dir.path());
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kIo);
  EXPECT_EQ(missing.error().message,
            "cannot read " + dir.file("endpoint") +
                ": No such file or directory (is goniod running? see `systemctl status goniod`; "
                "or give --url, or --state-dir for another daemon)");

  write_file(dir.file("endpoint"), "\n  \n");
  auto empty = gonio::api::read_endpoint(dir.path());
  ASSERT_FALSE(empty);
  EXPECT_EQ(empty.error().message,
            dir.file("endpoint") + ": empty (goniod writes its address there once it listens)");

  write_file(dir.file("endpoint"), "127.0.0.1 8470\n");
  auto bad = gonio::api::read_endpoint(dir.path());
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::kIo);
  EXPECT_EQ(bad.error().message, dir.file("endpoint") +
                                     ": \"127.0.0.1 8470\": not an address of the form "
                                     "http://HOST:PORT or https://HOST[:PORT]");

  // The client says the same, as an answer that never came (gonioctl: exit 5).
  ClientOptions options;
  options.state_dir = dir.path();
  Client client(options);
  auto status = client.status();
  ASSERT_FALSE(status);
  EXPECT_FALSE(status.error().answered());
  EXPECT_EQ(status.error().code, ErrorCode::kIo);
  EXPECT_EQ(status.error().message, bad.error().message);
}

TEST(ClientDiscovery, TokenFile) {
  TempDir dir;
  write_file(dir.file("token"), "  " + kToken + "\n");
  auto token = gonio::api::read_client_token(dir.file("token"));
  ASSERT_TRUE(token) << token.error().message;
  EXPECT_EQ(*token, kToken);
}

TEST(ClientDiscovery, TokenMissingUnreadableOrMalformed) {
  TempDir dir;
  auto missing = gonio::api::read_client_token(dir.file("token"));
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kRefused);
  EXPECT_EQ(missing.error().message,
            "cannot read " + dir.file("token") +
                ": No such file or directory (only who can read the token may drive the "
                "instrument, and goniod keeps it readable by its own user alone (mode 0600): run "
                "gonioctl as that user, e.g. `sudo -u goniod gonioctl ...`, or give "
                "--token-file)");

  write_file(dir.file("token"), "abc123\n");
  auto short_token = gonio::api::read_client_token(dir.file("token"));
  ASSERT_FALSE(short_token);
  EXPECT_EQ(
      short_token.error().message,
      dir.file("token") + ": not a token: expected 64 hexadecimal digits, found 6 characters");

  std::string bad = kToken;
  bad[10] = 'g';
  write_file(dir.file("token"), bad);
  auto not_hex = gonio::api::read_client_token(dir.file("token"));
  ASSERT_FALSE(not_hex);
  EXPECT_EQ(not_hex.error().message,
            dir.file("token") + ": not a token: character 11 is not a hexadecimal digit");

  if (::geteuid() != 0) {  // root reads any file: the permission case only for others
    write_file(dir.file("token"), kToken);
    ::chmod(dir.file("token").c_str(), 0);
    auto denied = gonio::api::read_client_token(dir.file("token"));
    ASSERT_FALSE(denied);
    EXPECT_NE(denied.error().message.find("Permission denied"), std::string::npos);
  }
}

}  // namespace
