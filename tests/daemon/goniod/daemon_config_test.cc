// The daemon configuration (docs/config.md): a good file gives its values and the engine's
// options; every kind of bad value is a problem naming the file, the line and the key;
// several problems are all reported, in file order; the command line overrides.
#include "gonio/goniod/daemon_config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "gonio/api/server.h"
#include "gonio/common/sha256.h"
#include "test_env.h"

namespace gonio::api {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

class DaemonConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // The instrument configuration beside the daemon's, as examples/ has them.
    instrument_text_ =
        gonio::testing::read_file(gonio::testing::source_path("examples/ref4-sim.toml"));
    ASSERT_FALSE(instrument_text_.empty());
    gonio::testing::write_file(dir_.file("ref4-sim.toml"), instrument_text_);
  }

  // The configuration `text` written as goniod.toml in the test's folder, then read.
  tl::expected<DaemonConfig, ConfigProblems> load(const std::string& text,
                                                  const DaemonOverrides& overrides = {}) {
    gonio::testing::write_file(path(), text);
    return load_daemon_config(path(), overrides);
  }
  std::string path() const { return dir_.file("goniod.toml"); }
  // The single problem of `text` (after a valid [daemon] head).
  std::string problem(const std::string& body) {
    auto c = load("[daemon]\ninstrument = \"ref4-sim.toml\"\n" + body);
    if (c) return "(no problem)";
    EXPECT_EQ(c.error().size(), 1u) << c.error().front().message;
    return c.error().front().message;
  }

  gonio::testing::TempDir dir_;
  std::string instrument_text_;
};

TEST_F(DaemonConfigTest, AGoodFileGivesItsValues) {
  auto c = load(R"(# goniod for the lab
[daemon]
instrument = "ref4-sim.toml"
instrument_name = "ref4-lab2"
state_dir = "state"
listen = "::1"
port = 0
token_file = "secret/token"
max_request_bytes = 4096
log_level = "debug"
resume_on_start = false
home_on_start = false

[daemon.store]
retention = "failed-only"
reserve_mb = 20

[daemon.run]
target_attempts = 5
calibration_validity_days = 7.5

[daemon.suspenders]
lamp_off = false
monitor_min_a = 0.95e-3
monitor_max_a = 1.05e-3
axis_fault = false
auto_resume = false
poll_ms = 250

[daemon.pipeline]
bin_px = 8
grazing_limit_deg = 80
sample_size_mm = 40
edge_margin_mm = 3
min_pixels = 32
)");
  ASSERT_TRUE(c) << c.error().front().message;
  const std::string state = dir_.file("state");
  EXPECT_EQ(c->origin, path());
  EXPECT_EQ(c->instrument_path, dir_.file("ref4-sim.toml"));
  EXPECT_EQ(c->state_dir(), state);
  EXPECT_EQ(c->listen, "::1");
  EXPECT_EQ(c->port, 0);
  EXPECT_EQ(c->token_file, state + "/secret/token");
  EXPECT_EQ(c->max_request_bytes, 4096u);
  EXPECT_EQ(c->log_level, "debug");
  EXPECT_EQ(c->endpoint_file(), state + "/endpoint");
  const engine::EngineOptions& e = c->engine;
  EXPECT_EQ(e.instrument_name, "ref4-lab2");
  EXPECT_EQ(e.instrument_config_hash, sha256_hex(instrument_text_));
  EXPECT_EQ(e.instrument.axes.size(), 4u);
  EXPECT_EQ(e.store_path, state + "/gonio.sqlite");
  EXPECT_EQ(e.calibration_path, state + "/calibration/calibration.json");
  EXPECT_EQ(e.store.retention, store::Retention::kFailedOnly);
  EXPECT_EQ(e.store.reserve_bytes, 20u << 20);
  EXPECT_EQ(e.target_attempts, 5);
  EXPECT_EQ(e.calibration_validity, std::chrono::seconds(648000));
  EXPECT_FALSE(e.resume_on_start);
  EXPECT_FALSE(e.home_on_start);
  EXPECT_FALSE(e.suspenders.lamp_off);
  EXPECT_DOUBLE_EQ(*e.suspenders.monitor_min_a, 0.95e-3);
  EXPECT_DOUBLE_EQ(*e.suspenders.monitor_max_a, 1.05e-3);
  EXPECT_FALSE(e.suspenders.axis_fault);
  EXPECT_FALSE(e.suspenders.auto_resume);
  EXPECT_EQ(e.suspenders.poll, std::chrono::milliseconds(250));
  EXPECT_EQ(e.pipeline.bin_px, 8);
  EXPECT_DOUBLE_EQ(e.pipeline.grazing_limit_deg, 80);
  EXPECT_DOUBLE_EQ(e.pipeline.sample_size_mm, 40);
  EXPECT_DOUBLE_EQ(e.pipeline.edge_margin_mm, 3);
  EXPECT_EQ(e.pipeline.min_pixels, 32);
  // The camera's configured timeout (ref4-sim.toml: timeout_ms = 1000) bounds a frame.
  EXPECT_EQ(e.capture.frame_timeout, std::chrono::milliseconds(1000));
}

TEST_F(DaemonConfigTest, DefaultsAreTheDocumentedOnes) {
  auto c = load("[daemon]\ninstrument = \"ref4-sim.toml\"\n");
  ASSERT_TRUE(c) << c.error().front().message;
  EXPECT_EQ(c->state_dir(), "/var/lib/goniod");
  EXPECT_EQ(c->token_file, "/var/lib/goniod/token");
  EXPECT_EQ(c->read_token_file, "/var/lib/goniod/read-token");
  EXPECT_TRUE(c->host_names.empty());
  EXPECT_EQ(c->listen, "127.0.0.1");
  EXPECT_EQ(c->port, 8470);
  EXPECT_EQ(c->max_request_bytes, 16u << 20);
  EXPECT_EQ(c->log_level, "info");
  EXPECT_EQ(c->engine.instrument_name, "ref4");  // the instrument configuration's own name
  EXPECT_EQ(c->engine.store.retention, store::Retention::kAll);
  EXPECT_EQ(c->engine.store.reserve_bytes, 1024u << 20);
  EXPECT_EQ(c->engine.target_attempts, 3);
  EXPECT_EQ(c->engine.calibration_validity, std::chrono::hours(24 * 30));
  EXPECT_TRUE(c->engine.resume_on_start);
  EXPECT_TRUE(c->engine.home_on_start);
  EXPECT_TRUE(c->engine.suspenders.lamp_off);
  EXPECT_FALSE(c->engine.suspenders.monitor_min_a);
  EXPECT_EQ(c->engine.pipeline.bin_px, 16);
}

TEST_F(DaemonConfigTest, EveryBadValueNamesFileLineAndKey) {
  const std::string f = path();
  EXPECT_EQ(problem("port = 70000\n"), f + ":3: daemon.port = 70000: must be in [0, 65535]");
  EXPECT_EQ(problem("port = \"80\"\n"), f + ":3: daemon.port = \"80\": must be an integer");
  EXPECT_EQ(problem("listen = \"lab.example.com\"\n"),
            f + ":3: daemon.listen = \"lab.example.com\": must be an IPv4 or IPv6 address (or "
                "localhost)");
  EXPECT_EQ(problem("state_dir = \"\"\n"), f + ":3: daemon.state_dir = \"\": must name a folder");
  EXPECT_EQ(problem("max_request_bytes = 10\n"),
            f + ":3: daemon.max_request_bytes = 10: must be in [1024, 1073741824]");
  EXPECT_EQ(problem("log_level = \"loud\"\n"),
            f + ":3: daemon.log_level = \"loud\": must be one of trace, debug, info, warn, "
                "error, critical, off");
  EXPECT_EQ(problem("home_on_start = 1\n"),
            f + ":3: daemon.home_on_start = 1: must be true or false");
  EXPECT_EQ(problem("instrument_name = \"ref 4\"\n"),
            f + ":3: daemon.instrument_name = \"ref 4\": must be 1 to 64 letters, digits, '-', "
                "'_' or '.'");
  EXPECT_EQ(problem("colour = \"blue\"\n"),
            f + ":3: daemon.colour: unknown key (known keys: instrument, instrument_name, "
                "state_dir, listen, plain_http_beyond_loopback, port, token_file, "
                "read_token_file, host_names, max_request_bytes, log_level, resume_on_start, "
                "home_on_start, store, run, suspenders, pipeline, calibration)");
  EXPECT_EQ(problem("host_names = \"lab\"\n"),
            f + ":3: daemon.host_names = \"lab\": must be an array of strings");
  EXPECT_EQ(problem("host_names = [\"lab\", \"lab:8470\"]\n"),
            f + ":3: daemon.host_names[1] = \"lab:8470\": must be a host name or an address, "
                "without a port");
  EXPECT_EQ(problem("host_names = [\"[::1]\"]\n"),
            f + ":3: daemon.host_names[0] = \"[::1]\": must be a host name or an address, "
                "without a port");
  EXPECT_EQ(problem("read_token_file = \"token\"\n"),
            f + ":3: daemon.read_token_file = \"/var/lib/goniod/token" +
                "\": the read token needs a file of its own, not the control token's");
  EXPECT_EQ(problem("store = 3\n"), f + ":3: daemon.store = 3: must be a table");
  EXPECT_EQ(problem("[daemon.store]\nretention = \"some\"\n"),
            f + ":4: daemon.store.retention = \"some\": must be \"all\", \"none\" or "
                "\"failed-only\"");
  EXPECT_EQ(problem("[daemon.store]\nreserve_mb = -1\n"),
            f + ":4: daemon.store.reserve_mb = -1: must be in [0, 16777216]");
  EXPECT_EQ(problem("[daemon.store]\nreserve = 1\n"),
            f + ":4: daemon.store.reserve: unknown key (known keys: retention, reserve_mb)");
  EXPECT_EQ(problem("[daemon.run]\ntarget_attempts = 0\n"),
            f + ":4: daemon.run.target_attempts = 0: must be in [1, 100]");
  EXPECT_EQ(problem("[daemon.run]\ncalibration_validity_days = 0\n"),
            f + ":4: daemon.run.calibration_validity_days = 0: must be in (0, 36500]");
  EXPECT_EQ(problem("[daemon.suspenders]\nmonitor_min_a = 2e-3\nmonitor_max_a = 1e-3\n"),
            f + ":5: daemon.suspenders.monitor_max_a = 0.001: must be above monitor_min_a = 0.002");
  EXPECT_EQ(problem("[daemon.suspenders]\nmonitor_min_a = -1\n"),
            f + ":4: daemon.suspenders.monitor_min_a = -1: must be in [0, 1] (amperes)");
  EXPECT_EQ(problem("[daemon.suspenders]\npoll_ms = 1\n"),
            f + ":4: daemon.suspenders.poll_ms = 1: must be in [10, 3600000]");
  EXPECT_EQ(problem("[daemon.pipeline]\nbin_px = 0\n"),
            f + ":4: daemon.pipeline.bin_px = 0: must be in [1, 1024]");
  EXPECT_EQ(problem("[daemon.pipeline]\ngrazing_limit_deg = 95\n"),
            f + ":4: daemon.pipeline.grazing_limit_deg = 95: must be in (0, 90]");
  EXPECT_EQ(problem("[daemon.pipeline]\nsample_size_mm = 10\nedge_margin_mm = 5\n"),
            f + ":5: daemon.pipeline.edge_margin_mm = 5: must be in [0, 5) (half of "
                "sample_size_mm)");
  EXPECT_EQ(problem("[daemon.pipeline]\nbin_px = 4\nmin_pixels = 17\n"),
            f + ":5: daemon.pipeline.min_pixels = 17: must be at most bin_px² = 16");
}

TEST_F(DaemonConfigTest, EveryProblemIsReportedInFileOrder) {
  auto c = load(R"([daemon]
instrument = "ref4-sim.toml"
[daemon.pipeline]
bin_px = "x"
[daemon.store]
retention = "some"
[daemon.run]
target_attempts = 0
)");
  ASSERT_FALSE(c);
  std::vector<std::string> messages;
  for (const Error& e : c.error())
    messages.push_back(e.message);
  const std::string f = path();
  EXPECT_THAT(messages,
              ElementsAre(f + ":4: daemon.pipeline.bin_px = \"x\": must be an integer",
                          f + ":6: daemon.store.retention = \"some\": must be \"all\", \"none\" "
                              "or \"failed-only\"",
                          f + ":8: daemon.run.target_attempts = 0: must be in [1, 100]"));
}

TEST_F(DaemonConfigTest, TheInstrumentConfigurationIsCheckedToo) {
  auto missing = load("[daemon]\ninstrument = \"nowhere.toml\"\n");
  ASSERT_FALSE(missing);
  ASSERT_EQ(missing.error().size(), 1u);
  EXPECT_EQ(missing.error().front().message,
            path() + ":2: daemon.instrument: " + dir_.file("nowhere.toml") +
                ": cannot read the instrument configuration: no such file");
  auto none = load("[daemon]\nport = 1\n");
  ASSERT_FALSE(none);
  EXPECT_THAT(none.error().front().message,
              HasSubstr("daemon.instrument: required string is missing"));
  // A bad instrument file: its own file and line.
  std::string broken = instrument_text_;
  broken.replace(broken.find("velocity = 20.0"), 15, "velocity = -3.0");
  gonio::testing::write_file(dir_.file("broken.toml"), broken);
  auto bad = load("[daemon]\ninstrument = \"broken.toml\"\n");
  ASSERT_FALSE(bad);
  EXPECT_THAT(bad.error().front().message, HasSubstr(dir_.file("broken.toml") + ":"));
  EXPECT_THAT(bad.error().front().message, HasSubstr("axis.light.velocity = -3"));
  // Not a daemon configuration at all.
  auto other = load("instrument = \"ref4\"\n");
  ASSERT_FALSE(other);
  EXPECT_THAT(other.error().front().message, HasSubstr("instrument: unknown key"));
  auto syntax = load("[daemon\n");
  ASSERT_FALSE(syntax);
  EXPECT_THAT(syntax.error().front().message, HasSubstr(path() + ":1:"));
  auto absent = load_daemon_config(dir_.file("absent.toml"));
  ASSERT_FALSE(absent);
  EXPECT_THAT(absent.error().front().message, HasSubstr("absent.toml: cannot read"));
}

TEST_F(DaemonConfigTest, TheCommandLineOverrides) {
  DaemonOverrides o;
  o.instrument = dir_.file("ref4-sim.toml");
  o.state_dir = dir_.file("elsewhere");
  o.listen = "0.0.0.0";
  o.port = 0;
  auto c = load(
      "[daemon]\ninstrument = \"nowhere.toml\"\nport = 9000\nlisten = \"127.0.0.1\"\n"
      "plain_http_beyond_loopback = true\n",
      o);
  ASSERT_TRUE(c) << c.error().front().message;
  EXPECT_EQ(c->instrument_path, dir_.file("ref4-sim.toml"));
  EXPECT_EQ(c->state_dir(), dir_.file("elsewhere"));
  EXPECT_EQ(c->token_file, dir_.file("elsewhere/token"));
  EXPECT_EQ(c->engine.store_path, dir_.file("elsewhere/gonio.sqlite"));
  EXPECT_EQ(c->listen, "0.0.0.0");
  EXPECT_EQ(c->port, 0);
  DaemonOverrides bad;
  bad.port = 65536;
  bad.listen = "nowhere";
  auto b = load("[daemon]\ninstrument = \"ref4-sim.toml\"\n", bad);
  ASSERT_FALSE(b);
  ASSERT_EQ(b.error().size(), 2u);
  EXPECT_EQ(b.error()[0].message,
            "--listen \"nowhere\": must be an IPv4 or IPv6 address (or localhost)");
  EXPECT_EQ(b.error()[1].message, "--port 65536: must be in [0, 65535]");
}

// Plain HTTP beyond loopback puts the tokens on the network in clear text: refused unless
// the configuration says so; any loopback address is fine.
TEST_F(DaemonConfigTest, AListenBeyondLoopbackIsRefusedUnlessAllowed) {
  const std::string head = "[daemon]\ninstrument = \"ref4-sim.toml\"\n";
  for (const char* loopback : {"127.0.0.1", "127.0.0.2", "::1", "localhost"})
    EXPECT_TRUE(load(head + "listen = \"" + loopback + "\"\n")) << loopback;
  for (const char* beyond : {"0.0.0.0", "192.0.2.7", "::", "2001:db8::1"}) {
    auto refused = load(head + "listen = \"" + beyond + "\"\n");
    ASSERT_FALSE(refused) << beyond;
    EXPECT_EQ(refused.error().front().message,
              path() + ":3: daemon.listen = \"" + beyond +
                  "\": beyond loopback the API and its tokens travel in clear text; keep goniod "
                  "on loopback behind a TLS proxy (examples/nginx/goniod.conf, docs/api.md), or "
                  "set daemon.plain_http_beyond_loopback = true to allow it");
    EXPECT_TRUE(load(head + "listen = \"" + beyond + "\"\nplain_http_beyond_loopback = true\n"))
        << beyond;
  }
  DaemonOverrides o;
  o.listen = "0.0.0.0";
  auto by_flag = load(head, o);
  ASSERT_FALSE(by_flag);
  EXPECT_THAT(by_flag.error().front().message, HasSubstr("--listen \"0.0.0.0\": beyond loopback"));
}

TEST_F(DaemonConfigTest, TheWhiteStandardsCertificateIsReadAndEachBadKeyNamed) {
  auto c = load(R"([daemon]
instrument = "ref4-sim.toml"
[daemon.calibration.white_standard]
reflectance_factor = 0.952
reflectance_factor_sigma = 0.0024
serial = "SRS-95-0417"
certificate_date = "2026-03-01"
)");
  ASSERT_TRUE(c) << c.error().front().message;
  const calibration::WhiteCertificate& w = c->engine.calibration_procedure.white.certificate;
  EXPECT_EQ(w.reflectance_factor, 0.952);
  EXPECT_EQ(w.reflectance_factor_sigma, 0.0024);
  EXPECT_EQ(w.serial, "SRS-95-0417");
  EXPECT_EQ(w.certificate_date, "2026-03-01");
  EXPECT_FALSE(w.table);
  EXPECT_THAT(describe(*c), HasSubstr("white std   R(0°/45°) = 0.952 ± 0.0024 (k = 1), serial "
                                      "SRS-95-0417, certificate of 2026-03-01\n"));
  // Without the table: the defaults, and the summary says so.
  auto d = load("[daemon]\ninstrument = \"ref4-sim.toml\"\n");
  ASSERT_TRUE(d);
  EXPECT_EQ(d->engine.calibration_procedure.white.certificate.reflectance_factor, 0.99);
  EXPECT_THAT(describe(*d), HasSubstr("(the default: no certificate configured"));

  // A certified table, relative to the configuration's folder.
  gonio::testing::write_file(dir_.file("srs95.csv"),
                             "theta_i,phi_i,theta_o,phi_o,brdf\n0,0,30,0,0.302\n0,0,60,0,0.301\n");
  auto t = load(
      "[daemon]\ninstrument = \"ref4-sim.toml\"\n[daemon.calibration.white_standard]\n"
      "table = \"srs95.csv\"\ntable_relative_sigma = 0.004\nserial = \"T-1\"\n");
  ASSERT_TRUE(t) << t.error().front().message;
  const calibration::WhiteCertificate& tw = t->engine.calibration_procedure.white.certificate;
  ASSERT_TRUE(tw.table);
  EXPECT_EQ(tw.table->size(), 2u);
  EXPECT_EQ(tw.table_file, dir_.file("srs95.csv"));
  EXPECT_EQ(tw.relative_sigma(), 0.004);

  // The date may be a TOML local date too.
  auto native = load(
      "[daemon]\ninstrument = \"ref4-sim.toml\"\n[daemon.calibration.white_standard]\n"
      "reflectance_factor = 0.95\ncertificate_date = 2026-03-01\n");
  ASSERT_TRUE(native) << native.error().front().message;
  EXPECT_EQ(native->engine.calibration_procedure.white.certificate.certificate_date, "2026-03-01");

  const std::string table_head = "[daemon.calibration.white_standard]\n";
  const std::string head = table_head + "reflectance_factor = 0.95\n";
  const std::string f = path() + ":5: daemon.calibration.white_standard.";
  EXPECT_EQ(problem(table_head + "reflectance_factor = 1.5\n"),
            path() +
                ":4: daemon.calibration.white_standard.reflectance_factor = 1.5: must be in "
                "[0.001, 1.2]");
  EXPECT_EQ(problem(head + "reflectance_factor_sigma = -0.01\n"),
            f + "reflectance_factor_sigma = -0.01: must be in [0, 0.5]");
  EXPECT_EQ(problem(table_head + "reflectance_factor = 0.5\nreflectance_factor_sigma = 0.3\n"),
            f + "reflectance_factor_sigma = 0.3: must be at most half of reflectance_factor (a "
                "standard uncertainty, k = 1)");
  EXPECT_EQ(problem(head + "certificate_date = \"2026-02-30\"\n"),
            f + "certificate_date: \"2026-02-30\": no such day");
  EXPECT_EQ(problem(head + "certificate_date = 2026\n"),
            f + "certificate_date = 2026: must be a date (2026-03-01)");
  EXPECT_EQ(problem(head + "serial = \"a\\tb\"\n"),
            f + "serial: must be at most 64 printable characters");
  EXPECT_EQ(problem(head + "table_relative_sigma = 0.01\n"),
            f + "table_relative_sigma: given without a certified table");
  EXPECT_THAT(problem(table_head + "serial = \"SRS-1\"\n"),
              HasSubstr("a certificate states reflectance_factor or a certified table"));
  EXPECT_THAT(problem(table_head + "table = \"absent.csv\"\n"),
              HasSubstr("daemon.calibration.white_standard.table"));
  EXPECT_THAT(problem(table_head + "table = \"srs95.csv\"\nreflectance_factor = 0.9\n"),
              HasSubstr("give either reflectance_factor or a certified table, not both"));
  EXPECT_THAT(problem(table_head + "table = \"srs95.csv\"\nreflectance_factor_sigma = 0.01\n"),
              HasSubstr("reflectance_factor_sigma: given with a certified table"));
  EXPECT_THAT(problem(head + "colour = \"white\"\n"), HasSubstr("colour: unknown key"));
}

TEST(EndpointUrl, WildcardsBecomeLoopbackAndIpv6GetsBrackets) {
  EXPECT_EQ(endpoint_url("127.0.0.1", 8470), "http://127.0.0.1:8470");
  EXPECT_EQ(endpoint_url("0.0.0.0", 1), "http://127.0.0.1:1");
  EXPECT_EQ(endpoint_url("::", 2), "http://[::1]:2");
  EXPECT_EQ(endpoint_url("fe80::1", 3), "http://[fe80::1]:3");
  EXPECT_EQ(endpoint_url("192.168.1.20", 4), "http://192.168.1.20:4");
}

TEST(DaemonCalibrationBoards, AreReadAndAnEvenSumIsRefused) {
  gonio::testing::TempDir dir;
  const std::string instrument = gonio::testing::source_path("examples/ref4-sim.toml");
  const std::string good = dir.file("good.toml");
  gonio::testing::write_file(good, "[daemon]\ninstrument = \"" + instrument +
                                       "\"\nstate_dir = \"" + dir.path() +
                                       "\"\n[daemon.calibration]\n"
                                       "board = { squares_x = 15, squares_y = 12, square_mm = 5 }\n"
                                       "use_large_board = false\n");
  auto c = load_daemon_config(good, {});
  ASSERT_TRUE(c) << (c ? "" : c.error().front().message);
  const auto& g = c->engine.calibration_procedure.geometric;
  EXPECT_EQ(g.board.squares_x, 15);
  EXPECT_EQ(g.board.squares_y, 12);
  EXPECT_DOUBLE_EQ(g.board.square_m, 0.005);
  EXPECT_TRUE(g.intrinsics_poses.empty());
  const std::string bad = dir.file("bad.toml");
  gonio::testing::write_file(bad, "[daemon]\ninstrument = \"" + instrument +
                                      "\"\nstate_dir = \"" + dir.path() +
                                      "\"\n[daemon.calibration]\n"
                                      "board = { squares_x = 12, squares_y = 12 }\n");
  auto refused = load_daemon_config(bad, {});
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().front().message.find("must be odd"), std::string::npos)
      << refused.error().front().message;
}

}  // namespace
}  // namespace gonio::api
