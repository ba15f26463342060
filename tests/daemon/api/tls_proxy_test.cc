// examples/nginx/goniod.conf in front of goniod's API, as the documentation tells a lab to
// run it: Debian's nginx, started here on loopback with a self-signed certificate the test
// makes (openssl), its listen port, name, certificate and upstream set to the test's own and
// nothing else changed, forwards HTTPS to an ApiServer over a FakeControl. Over TLS, with the
// certificate verified: reads with the read token, a POST with the control token reaches the
// engine and with the read token is refused, a request without a token gets goniod's 401, the
// Host nginx forwards is checked by goniod (a name of its host_names passes, another gets 421),
// gonioctl's client reads and drives over https (and refuses a certificate it does not trust),
// and the event stream works through the proxy (an
// event published after the stream opened arrives while the stream stays open).
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "client_fake_daemon.h"
#include "fake_control.h"
#include "gonio/api/client.h"
#include "gonio/api/server.h"
#include "gonio/api/token.h"
#include "test_env.h"

namespace gonio::api::testing {
namespace {

using ::testing::HasSubstr;
using namespace std::chrono_literals;
using json = nlohmann::json;

constexpr const char* kNginx = "/usr/sbin/nginx";

// `text` with `from` replaced by `to`, which must be there exactly once.
std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "examples/nginx/goniod.conf no longer has: " << from;
  if (at == std::string::npos) return text;
  EXPECT_EQ(text.find(from, at + 1), std::string::npos) << "more than once: " << from;
  return text.replace(at, from.size(), to);
}

// nginx in the foreground, one process, everything it writes in `dir`; stopped by its pid.
class Nginx {
 public:
  Nginx(const gonio::testing::TempDir& dir, const std::string& site) : dir_(dir) {
    const std::string conf = dir.file("nginx.conf");
    std::string temp;
    for (const char* t : {"client_body", "proxy", "fastcgi", "uwsgi", "scgi"})
      temp += fmt::format("  {}_temp_path {};\n", t, dir.file(std::string(t) + "-temp"));
    gonio::testing::write_file(dir.file("goniod.conf"), site);
    gonio::testing::write_file(
        conf, fmt::format("daemon off;\nmaster_process off;\npid {};\nerror_log {} info;\n"
                          "events {{ worker_connections 64; }}\nhttp {{\n  access_log {};\n{}"
                          "  include {};\n}}\n",
                          dir.file("nginx.pid"), dir.file("error.log"), dir.file("access.log"),
                          temp, dir.file("goniod.conf")));
    pid_ = ::fork();
    if (pid_ == 0) {
      ::execl(kNginx, kNginx, "-p", dir.path().c_str(), "-e", dir.file("error.log").c_str(), "-c",
              conf.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }
  ~Nginx() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    int status = 0;
    ::waitpid(pid_, &status, 0);
  }
  bool running() const {
    int status = 0;
    return pid_ > 0 && ::waitpid(pid_, &status, WNOHANG) == 0;
  }
  std::string log() const { return gonio::testing::read_file(dir_.file("error.log")); }

 private:
  const gonio::testing::TempDir& dir_;
  pid_t pid_ = -1;
};

TEST(TlsProxy, TheExampleNginxConfigurationServesTheApiOverTls) {
  ASSERT_TRUE(std::filesystem::exists(kNginx))
      << kNginx << " is missing: scripts/install-deps.sh --for test installs nginx-light";
  gonio::testing::TempDir dir;
  const std::string crt = dir.file("localhost.pem"), key = dir.file("localhost.key");
  const auto made = gonio::testing::run_command(
      {"openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", key, "-out", crt,
       "-days", "1", "-subj", "/CN=localhost", "-addext", "subjectAltName=DNS:localhost"});
  ASSERT_EQ(made.exit_code, 0) << made.out;

  FakeControl control;
  ServerOptions o;
  o.port = 0;
  o.token = *generate_token();
  o.read_token = *generate_token();
  o.keep_alive = 200ms;
  o.host_names = {"lab-gonio.test"};
  ApiServer server(control, o);
  ASSERT_TRUE(server.start());

  const int port = gonio::testing::unused_port();
  std::string site =
      gonio::testing::read_file(gonio::testing::source_path("examples/nginx/goniod.conf"));
  site = replaced(site, "listen 443 ssl;", fmt::format("listen 127.0.0.1:{} ssl;", port));
  site =
      replaced(site, "server_name lab-gonio.example.org;", "server_name lab-gonio.test localhost;");
  site = replaced(site, "/etc/ssl/certs/lab-gonio.example.org.pem", crt);
  site = replaced(site, "/etc/ssl/private/lab-gonio.example.org.key", key);
  site = replaced(site, "proxy_pass http://127.0.0.1:8470;",
                  fmt::format("proxy_pass http://127.0.0.1:{};", server.port()));
  Nginx nginx(dir, site);

  httplib::SSLClient https("localhost", port);
  https.set_ca_cert_path(crt.c_str());
  https.enable_server_certificate_verification(true);
  https.set_connection_timeout(2s);
  https.set_read_timeout(10s);
  const httplib::Headers read = {{"Authorization", "Bearer " + o.read_token}};
  const httplib::Headers control_token = {{"Authorization", "Bearer " + o.token}};
  // Ready when it answers over TLS.
  int status = 0;
  ASSERT_TRUE(gonio::testing::wait_until(
      [&] {
        auto r = https.Get("/api/v1/status", read);
        status = r ? r->status : 0;
        return r || !nginx.running();
      },
      10s, 20ms))
      << nginx.log();
  ASSERT_TRUE(nginx.running()) << nginx.log();
  EXPECT_EQ(status, 200) << nginx.log();
  auto s = https.Get("/api/v1/status", read);
  ASSERT_TRUE(s);
  EXPECT_EQ(json::parse(s->body)["state"], "idle");

  // nginx forwards the name the client asked for: one of goniod's host_names passes, another
  // is misdirected.
  httplib::Headers named = read;
  named.emplace("Host", "lab-gonio.test");
  auto by_name = https.Get("/api/v1/status", named);
  ASSERT_TRUE(by_name);
  EXPECT_EQ(by_name->status, 200) << by_name->body;
  httplib::Headers other = read;
  other.emplace("Host", "other.test");
  auto misdirected = https.Get("/api/v1/status", other);
  ASSERT_TRUE(misdirected);
  EXPECT_EQ(misdirected->status, 421) << misdirected->body;
  EXPECT_THAT(json::parse(misdirected->body)["error"]["message"].get<std::string>(),
              HasSubstr("Host \"other.test\" is not a name of this server"));

  auto anonymous = https.Get("/api/v1/status");
  ASSERT_TRUE(anonymous);
  EXPECT_EQ(anonymous->status, 401);
  EXPECT_THAT(anonymous->body, HasSubstr("missing Authorization"));
  auto refused = https.Post("/api/v1/home", read, "", "application/json");
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 403);
  EXPECT_TRUE(control.calls().empty());
  auto home = https.Post("/api/v1/home", control_token, "", "application/json");
  ASSERT_TRUE(home);
  EXPECT_EQ(home->status, 200) << home->body;
  EXPECT_EQ(control.calls(), std::vector<std::string>{"home"});

  // gonioctl's client over https: the read token reads, the control token drives; without the
  // test's CA the certificate is refused, saying so.
  gonio::testing::TempDir state;
  gonio::testing::write_file(state.file("token"), o.token + "\n");
  gonio::testing::write_file(state.file("read-token"), o.read_token + "\n");
  ClientOptions co;
  co.url = fmt::format("https://localhost:{}", port);
  co.state_dir = state.path();
  co.ca_cert_file = crt;
  Client client(co);
  auto seen_status = client.status();
  ASSERT_TRUE(seen_status) << seen_status.error().message;
  EXPECT_EQ((*seen_status)["state"], "idle");
  ASSERT_TRUE(client.home());
  EXPECT_EQ(control.calls(), (std::vector<std::string>{"home", "home"}));
  co.ca_cert_file.clear();
  auto untrusted = Client(co).status();
  ASSERT_FALSE(untrusted);
  EXPECT_THAT(untrusted.error().message,
              HasSubstr("the server's TLS certificate is not one this host trusts"));

  // The event stream through the proxy: an event published once the stream is open arrives
  // while the stream is still open.
  std::mutex mutex;
  std::string text;
  std::atomic<bool> stop{false};
  std::thread reader([&] {
    httplib::SSLClient events("localhost", port);
    events.set_ca_cert_path(crt.c_str());
    events.enable_server_certificate_verification(true);
    events.set_read_timeout(10s);
    (void)events.Get("/api/v1/events", read, [&](const char* data, std::size_t n) {
      std::lock_guard lock(mutex);
      text.append(data, n);
      return !stop.load();
    });
  });
  const auto seen = [&](const std::string& what) {
    return gonio::testing::wait_until(
        [&] {
          std::lock_guard lock(mutex);
          return text.find(what) != std::string::npos;
        },
        5s, 5ms);
  };
  EXPECT_TRUE(seen(": goniod events")) << text;
  engine::Event e;
  e.kind = "progress";
  e.message = "through the proxy";
  e.data = {{"done", 1}};
  control.events().publish(e);
  EXPECT_TRUE(seen("through the proxy")) << text;
  stop = true;  // the reader leaves at the next keep-alive comment (every 200 ms)
  reader.join();
}

}  // namespace
}  // namespace gonio::api::testing
