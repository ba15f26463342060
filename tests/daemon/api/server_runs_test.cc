// The store's routes of the API against a real store file the test writes (store::Store as
// the writer, the server with a read-only one): runs newest first, one run with its plan,
// provenance and targets, the exports (a sample file, the fit JSON gonio-fit writes, a MERL
// table) and their refusals.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <random>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "gonio/brdf/factory.h"
#include "gonio/brdf/merl.h"
#include "gonio/brdf/sample_file.h"
#include "gonio/brdf/shading_frame.h"
#include "gonio/store/store.h"
#include "server_fixture.h"
#include "test_env.h"

namespace gonio::api::testing {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

constexpr int kTargets = 6;
constexpr int kPerTarget = 80;
constexpr const char* kJson = "application/json";

// The fit result without its times: "time_s", and the phase times in the last line of a
// selection's reason ("40 fits in 0.22 s: ... (0.20 s) ...").
std::string without_time(const std::string& fit_json) {
  const std::string t =
      std::regex_replace(fit_json, std::regex(R"("time_s": [-0-9.e+]+)"), "\"time_s\": T");
  return std::regex_replace(t, std::regex(R"([0-9]+\.[0-9]+ s\b)"), "T s");
}

class Runs : public ServerTest {
 protected:
  void SetUp() override {
    db_ = dir_.file("gonio.sqlite");
    write_store();
    ServerOptions o;
    o.store_path = db_;
    o.fit_threads = 1;
    o.max_fits = 1;
    o.max_fits_waiting = 1;
    start(o);
  }

  // Run 1: kTargets committed targets of lambert+ggx samples (ρ 0.3, ks 0.5, α 0.15), every
  // tenth spoiled and flagged saturated; run 2: created, nothing committed.
  void write_store() {
    auto model = brdf::make_model("lambert+ggx");
    ASSERT_TRUE(model);
    const double truth[] = {0.3, 0.5, 0.15};
    store::StoreOptions o;
    o.reserve_bytes = 0;
    o.retention = store::Retention::kNone;
    auto s = store::Store::open(db_, o);
    ASSERT_TRUE(s) << s.error().message;
    store::RunSpec spec;
    spec.plan = "# glossy\n[targets]\nkind = \"grid\"\n";
    spec.provenance.sample_id = "glossy-1";
    spec.provenance.operator_name = "A. Tester";
    for (int t = 0; t < kTargets; ++t)
      spec.targets.push_back({10.0 * t, 0, 20.0 + 5 * t, 180, {10.0 * t, -20.0 - 5 * t, 0, 0}});
    auto run = s->create_run(spec);
    ASSERT_TRUE(run);
    ASSERT_TRUE(s->set_run_state(*run, store::RunState::kRunning));
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(0, 1);
    for (int t = 0; t < kTargets; ++t) {
      store::TargetCommit c;
      c.target = t;
      for (int k = 0; k < kPerTarget; ++k) {
        brdf::MeasuredSample r;
        r.theta_i_deg = 75 * std::sqrt(u(rng));
        r.phi_i_deg = 0;
        r.theta_o_deg = 75 * std::sqrt(u(rng));
        r.phi_o_deg = k % 2 ? 180 + 20 * (u(rng) - 0.5) : 360 * u(rng);
        r.brdf = model->eval(truth, brdf::direction_from_angles_deg(r.theta_i_deg, r.phi_i_deg),
                             brdf::direction_from_angles_deg(r.theta_o_deg, r.phi_o_deg));
        r.sigma = 0.01 * r.brdf;
        r.pixels = 64;
        if (k % 10 == 0) {
          r.flags = 1;  // saturated: rejected by the default mask
          r.brdf *= 5;
        }
        c.samples.push_back(r);
      }
      ASSERT_TRUE(s->commit_target(*run, c));
    }
    uuid_ = s->run(*run)->uuid;
    store::RunSpec second;
    second.plan = "# white";
    second.provenance.sample_id = "white-tile";
    second.targets.resize(3);
    ASSERT_TRUE(s->create_run(second));
  }

  gonio::testing::TempDir dir_;
  std::string db_;
  std::string uuid_;
};

TEST_F(Runs, ListsRunsNewestFirst) {
  auto r = http().Get("/api/v1/runs");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const json runs = body(r)["runs"];
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0]["id"], 2);
  EXPECT_EQ(runs[0]["state"], "created");
  EXPECT_EQ(runs[0]["sample"], "white-tile");
  EXPECT_EQ(runs[0]["done"], 0);
  EXPECT_EQ(runs[1]["id"], 1);
  EXPECT_EQ(runs[1]["uuid"], uuid_);
  EXPECT_EQ(runs[1]["state"], "running");
  EXPECT_EQ(runs[1]["operator"], "A. Tester");
  EXPECT_EQ(runs[1]["targets"], kTargets);
  EXPECT_EQ(runs[1]["done"], kTargets);
  EXPECT_TRUE(runs[1]["calibration"].is_null());
  EXPECT_FALSE(runs[1]["created"].get<std::string>().empty());
  EXPECT_EQ(runs[1]["finished"], "");
}

TEST_F(Runs, ShowsOneRunWithPlanProvenanceAndTargets) {
  auto r = http().Get("/api/v1/runs/1");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const json run = body(r);
  EXPECT_EQ(run["plan"], "# glossy\n[targets]\nkind = \"grid\"\n");
  EXPECT_EQ(run["provenance"]["sample_id"], "glossy-1");
  EXPECT_EQ(run["provenance"]["format_version"], 1);
  EXPECT_FALSE(run.contains("target_list"));
  auto by_uuid = http().Get("/api/v1/runs/" + uuid_ + "?targets=1");
  ASSERT_TRUE(by_uuid);
  ASSERT_EQ(by_uuid->status, 200);
  const json targets = body(by_uuid)["target_list"];
  ASSERT_EQ(targets.size(), static_cast<std::size_t>(kTargets));
  EXPECT_EQ(targets[2]["index"], 2);
  EXPECT_EQ(targets[2]["state"], "done");
  EXPECT_EQ(targets[2]["attempts"], 1);
  EXPECT_DOUBLE_EQ(targets[2]["theta_i"].get<double>(), 20);
  EXPECT_DOUBLE_EQ(targets[2]["theta_o"].get<double>(), 30);
  EXPECT_FALSE(targets[2]["committed"].get<std::string>().empty());

  EXPECT_EQ(http().Get("/api/v1/runs/9")->status, 404);
  EXPECT_THAT(error_message(http().Get("/api/v1/runs/9")), HasSubstr("no run 9"));
  EXPECT_EQ(http().Get("/api/v1/runs/00000000-0000-4000-8000-000000000000")->status, 404);
  auto bad = http().Get("/api/v1/runs/abc");
  EXPECT_EQ(bad->status, 400);
  EXPECT_THAT(error_message(bad), HasSubstr("must be a run id"));
  EXPECT_EQ(http().Get("/api/v1/runs/1?targets=yes")->status, 400);
}

TEST_F(Runs, ExportsTheSamplesAsASampleFile) {
  auto r = http().Get("/api/v1/runs/1/export?format=csv");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/csv; charset=utf-8");
  EXPECT_EQ(r->body.rfind("# gonio samples format_version=1\n", 0), 0u);
  auto set = brdf::parse_samples(r->body, "export");
  ASSERT_TRUE(set) << set.error().message;
  EXPECT_EQ(set->size(), static_cast<std::size_t>(kTargets * kPerTarget * 9 / 10));
  auto all = http().Get("/api/v1/runs/1/export?format=csv&rejected=1");
  auto all_set = brdf::parse_samples(all->body, "export");
  ASSERT_TRUE(all_set);
  EXPECT_EQ(all_set->size(), static_cast<std::size_t>(kTargets * kPerTarget));

  // Nothing committed yet: a valid file with its header and no rows.
  auto empty = http().Get("/api/v1/runs/2/export?format=csv");
  ASSERT_EQ(empty->status, 200);
  auto none = brdf::parse_samples(empty->body, "export", {});
  ASSERT_TRUE(none) << none.error().message;
  EXPECT_EQ(none->size(), 0u);
}

TEST_F(Runs, TheFitJsonIsGonioFitsByteForByte) {
  auto r = http().Get("/api/v1/runs/1/export?format=fit&model=lambert%2Bggx");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json fit = json::parse(r->body);
  EXPECT_EQ(fit["model"], "lambert+ggx");
  EXPECT_NEAR(fit["params"]["lambert.rho"].get<double>(), 0.3, 1e-6);
  EXPECT_NEAR(fit["params"]["ggx.ks"].get<double>(), 0.5, 1e-6);
  EXPECT_NEAR(fit["params"]["ggx.alpha"].get<double>(), 0.15, 1e-6);
  EXPECT_EQ(fit["metrics"]["n"], kTargets * kPerTarget * 9 / 10);
  EXPECT_EQ(fit["store"]["run"], 1);
  EXPECT_EQ(fit["store"]["samples_left_out_rejected"], kTargets * kPerTarget / 10);
  EXPECT_EQ(fit["store"]["units"], "relative");

  const auto cli = gonio::testing::run_command(
      {gonio::testing::program_path("gonio-fit"), "--store", db_, "--run", "1", "--model",
       "lambert+ggx", "--threads", "1", "-o", dir_.file("cli.json")});
  ASSERT_EQ(cli.exit_code, 0) << cli.out;
  EXPECT_EQ(without_time(r->body), without_time(gonio::testing::read_file(dir_.file("cli.json"))));

  auto post = http().Post("/api/v1/runs/1/fit", auth(), R"({"model": "lambert+ggx"})", kJson);
  ASSERT_TRUE(post);
  ASSERT_EQ(post->status, 200);
  EXPECT_EQ(without_time(post->body), without_time(r->body));
}

TEST_F(Runs, AutoSelectionIsGonioFitsToo) {
  auto post = http().Post("/api/v1/runs/1/fit", auth(), "{}", kJson);  // model defaults to auto
  ASSERT_TRUE(post);
  ASSERT_EQ(post->status, 200) << post->body;
  const json fit = json::parse(post->body);
  EXPECT_EQ(fit["selection"]["chosen"], fit["model"]);
  EXPECT_GE(fit["selection"]["candidates"].size(), 2u);
  const auto cli = gonio::testing::run_command({gonio::testing::program_path("gonio-fit"),
                                                "--store", db_, "--run", uuid_, "--model", "auto",
                                                "--threads", "1", "-o", dir_.file("auto.json")});
  ASSERT_EQ(cli.exit_code, 0) << cli.out;
  EXPECT_EQ(without_time(post->body),
            without_time(gonio::testing::read_file(dir_.file("auto.json"))));
}

TEST_F(Runs, ExportsTheFitAsAMerlTable) {
  auto r = http().Get("/api/v1/runs/1/export?format=merl&model=lambert%2Bggx");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/octet-stream");
  ASSERT_EQ(r->body.size(), 12 + 3 * brdf::MerlTable::kCellsPerChannel * sizeof(double));
  gonio::testing::write_file(dir_.file("fit.binary"), r->body);
  auto table = brdf::MerlTable::read(dir_.file("fit.binary"));
  ASSERT_TRUE(table) << table.error().message;
  // Away from the specular peak, where the table's cells resolve the model, it holds the
  // fitted model's value (the truth, to the fit's accuracy).
  auto model = brdf::make_model("lambert+ggx");
  const double truth[] = {0.3, 0.5, 0.15};
  const auto wi = brdf::direction_from_angles_deg(20, 0),
             wo = brdf::direction_from_angles_deg(40, 90);
  EXPECT_NEAR(table->eval(0, wi, wo, brdf::MerlLookup::kTrilinear), model->eval(truth, wi, wo),
              0.05 * model->eval(truth, wi, wo));
}

TEST_F(Runs, RefusesBadExports) {
  struct Case {
    std::string query;
    int status;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"", 400, "query.format: required (csv, fit or merl)"},
      {"?format=xml", 400, R"(query.format = "xml": must be csv, fit or merl)"},
      {"?format=fit", 400, "query.model: required for format=fit"},
      {"?format=csv&model=lambert", 400, "query.model: only for format=fit or merl"},
      {"?format=fit&model=lambert&rejected=1", 400, "only for format=csv"},
      {"?format=csv&rejected=2", 400, R"(query.rejected = "2": must be 0 or 1)"},
      {"?format=fit&model=nosuch", 400, "nosuch"},
      {"?format=fit&model=lambert&loss=square", 400, "square"},
      {"?format=csv&format=fit", 400, "query.format: given more than once"},
      {"?format=csv&colour=red", 400, "query.colour: unknown parameter"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.query);
    auto r = http().Get("/api/v1/runs/1/export" + c.query);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, c.status);
    EXPECT_THAT(error_message(r), HasSubstr(c.message));
  }
  // A run with nothing committed cannot be fitted yet.
  auto r = http().Get("/api/v1/runs/2/export?format=fit&model=lambert");
  EXPECT_EQ(r->status, 409);
  EXPECT_THAT(error_message(r), HasSubstr("run 2: no samples to fit (0 of 3 targets committed"));
  auto fit =
      http().Post("/api/v1/runs/1/fit", auth(), R"({"model": "lambert", "iterations": 3})", kJson);
  EXPECT_EQ(fit->status, 400);
  EXPECT_THAT(error_message(fit),
              HasSubstr("body.iterations: unknown key (known keys: model, loss)"));
  EXPECT_EQ(http().Get("/api/v1/status")->status, 200);
}

// A burst of model selections (each some tenths of a second) on a server that fits one at a
// time with one waiting: the first two are fitted, in turn; those that find both places
// taken get 503 with Retry-After at once; every request gets one of the two; afterwards the
// places are free again.
TEST_F(Runs, FitsTakeTurnsAndABurstBeyondTheQueueIs503) {
  constexpr int kBurst = 8;
  std::vector<int> statuses(kBurst, 0);
  std::vector<std::string> retry_after(kBurst), messages(kBurst);
  std::vector<std::thread> threads;
  std::atomic<int> ready{0};
  for (int k = 0; k < kBurst; ++k) {
    threads.emplace_back([&, k] {
      httplib::Client c("127.0.0.1", server_->port());
      c.set_bearer_token_auth(read_token_);
      c.set_read_timeout(std::chrono::seconds(60));
      ++ready;
      while (ready.load() < kBurst)
        std::this_thread::yield();
      auto r = c.Get("/api/v1/runs/1/export?format=fit&model=auto");
      if (!r) return;
      statuses[std::size_t(k)] = r->status;
      retry_after[std::size_t(k)] = r->get_header_value("Retry-After");
      messages[std::size_t(k)] = error_message(r);
    });
  }
  for (std::thread& t : threads)
    t.join();
  int fitted = 0, busy = 0;
  for (int k = 0; k < kBurst; ++k) {
    if (statuses[std::size_t(k)] == 200) ++fitted;
    if (statuses[std::size_t(k)] == 503) {
      ++busy;
      EXPECT_EQ(retry_after[std::size_t(k)], "10");
      EXPECT_THAT(messages[std::size_t(k)],
                  HasSubstr("fits: 1 running and 1 waiting, the most this daemon takes"));
    }
  }
  std::printf("a burst of %d model selections: %d fitted, %d refused with 503\n", kBurst, fitted,
              busy);
  EXPECT_EQ(fitted + busy, kBurst);
  EXPECT_GE(fitted, 2);
  EXPECT_GE(busy, 1);
  auto after = http().Get("/api/v1/runs/1/export?format=fit&model=lambert%2Bggx");
  ASSERT_TRUE(after);
  EXPECT_EQ(after->status, 200);
}

TEST(RunsWithoutStore, NoStoreMeansNoRunsYet) {
  FakeControl control;
  gonio::testing::TempDir dir;
  ServerOptions o;
  o.port = 0;
  o.token = *generate_token();
  o.read_token = *generate_token();
  o.store_path = dir.file("absent.sqlite");
  ApiServer server(control, o);
  ASSERT_TRUE(server.start());
  httplib::Client http("127.0.0.1", server.port());
  http.set_bearer_token_auth(o.read_token);
  auto list = http.Get("/api/v1/runs");
  ASSERT_TRUE(list);
  EXPECT_EQ(list->status, 200);
  EXPECT_EQ(json::parse(list->body)["runs"].size(), 0u);
  auto one = http.Get("/api/v1/runs/1");
  EXPECT_EQ(one->status, 404);
  EXPECT_THAT(ServerTest::error_message(one), HasSubstr("does not exist"));
  auto abort =
      http.Post("/api/v1/runs/1/abort", {{"Authorization", "Bearer " + o.token}}, "", kJson);
  EXPECT_EQ(abort->status, 200);  // by id: the engine decides
  EXPECT_EQ(control.calls(), std::vector<std::string>{"abort 1"});
}

}  // namespace
}  // namespace gonio::api::testing
