// kill -9 of goniod at random moments of a sweep (issue 6, "Tests"): at least 20 SIGKILLs,
// each followed by a restart on the same state folder (resume_on_start), until the run
// finishes; then its samples are exactly those of an uninterrupted run of the same plan: the
// exported sample file byte for byte, and in the store every target done after one attempt,
// its sample rows equal (operator==, every column) and its frames the same images (every
// pixel of the stored 16-bit PNGs), exposures and monitor readings. No sample lost, none
// duplicated.
//
// Why an exact comparison holds (docs/simulator.md, "Determinism"): one gonio-sim serves both
// runs; its lamp is warm at once and does not drift, so a frame depends only on the seed,
// where the gantry was sent, the exposure and the frame's index since the last move command.
// A restarted goniod homes the gantry and then sends the interrupted target's move again, so
// the redone target's frames are those of its first try. What is not compared, because it is
// wall time by nature: the UTC times of targets and frames, and the store's row ids; nor the
// frame files' SHA-256, since each PNG carries its run's uuid in a text chunk.
//
// Where the kills land: each kill is aimed at a stage (move, expose, commit, or the homing of
// the restart), found by polling GET /api/v1/status, then a seeded random delay within that
// stage's typical length (from the reference run's target_committed lines); the stage the
// status showed just before the kill is what is counted. Kills alternate between the target
// the restarted daemon measures first (the redone one) and a later one, so that the run keeps
// going while at least kMinKills land before it ends. GONIO_E2E_SEED changes the seed.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "e2e_rig.h"
#include "gonio/store/store.h"

namespace gonio::e2e {
namespace {

using namespace std::chrono_literals;

constexpr int kTargets = 12;  // θ_i 0, 10, … 50 × θ_o 30, 50
constexpr int kMinKills = 22;

// The median of each stage's duration in a goniod log's target_committed lines, seconds.
std::map<std::string, double> median_stage_s(const std::string& log) {
  std::map<std::string, std::vector<double>> all;
  const std::regex line("event=target_committed[^\n]*");
  const std::regex field("(move|expose|pipeline|commit)_s=([0-9.eE+-]+)");
  for (auto it = std::sregex_iterator(log.begin(), log.end(), line); it != std::sregex_iterator();
       ++it) {
    const std::string l = it->str();
    for (auto f = std::sregex_iterator(l.begin(), l.end(), field); f != std::sregex_iterator(); ++f)
      all[(*f)[1]].push_back(std::stod((*f)[2]));
  }
  std::map<std::string, double> out;
  for (auto& [k, v] : all) {
    std::sort(v.begin(), v.end());
    out[k] = v[v.size() / 2];
  }
  return out;
}

std::optional<json> get_json(httplib::Client& http, const std::string& path) {
  auto r = http.Get(path);
  if (!r || r->status != 200) return std::nullopt;
  json j = json::parse(r->body, nullptr, false);
  if (j.is_discarded()) return std::nullopt;
  return j;
}

// What status says of the current run: its done count and the current target's stage
// ("" when no target is being measured), or the daemon's state ("homing", …) instead.
struct Seen {
  std::string state, stage;
  int done = -1, target = -1;
  bool run_current = false;
};
Seen seen_of(const json& s) {
  Seen out;
  out.state = s.value("state", "");
  if (s.contains("run") && s["run"].is_object()) {
    out.run_current = true;
    out.done = s["run"].value("done", -1);
    if (s["run"].contains("current") && s["run"]["current"].is_object()) {
      out.stage = s["run"]["current"].value("stage", "");
      out.target = s["run"]["current"].value("target", -1);
    }
  }
  return out;
}

std::uint32_t seed() {
  const char* v = std::getenv("GONIO_E2E_SEED");
  return v != nullptr && *v != '\0' ? std::uint32_t(std::strtoul(v, nullptr, 10)) : 20260613u;
}

store::Store open_store(const std::string& path) {
  store::StoreOptions o;
  o.read_only = true;
  auto s = store::Store::open(path, o);
  EXPECT_TRUE(s) << s.error().message;
  return std::move(*s);
}

TEST(GoniodKill, RunKilledOver20TimesMatchesAnUninterruptedRunExactly) {
  const auto t_start = std::chrono::steady_clock::now();
  TempDir scratch;
  gonio::testing::SimProcess sim(deterministic_sim_config(scratch), {"--time-scale", kTimeScale});
  ASSERT_TRUE(sim.ready()) << sim.log();
  const std::string plan = scratch.file("kill-grid.toml");
  gonio::testing::write_file(plan, grid_plan("e2e-kill", 50, 10));

  // The uninterrupted reference run.
  DaemonDir ref(sim.client_config(), "reference");
  std::string ref_csv, ref_log;
  {
    auto goniod = ref.start("reference.log");
    ASSERT_TRUE(goniod->running());
    const CommandResult r = ref.gonioctl({"submit", plan, "--wait", "--allow-uncalibrated"});
    ASSERT_EQ(r.exit_code, 0) << r.out << goniod->log();
    const CommandResult csv = ref.gonioctl({"export", "1", "--format", "csv"});
    ASSERT_EQ(csv.exit_code, 0) << csv.out;
    ref_csv = csv.out;
    EXPECT_EQ(goniod->stop(), 0) << goniod->log();
    ref_log = goniod->log();
  }
  const auto t_reference = std::chrono::steady_clock::now();
  std::map<std::string, double> stage_s = median_stage_s(ref_log);
  ASSERT_EQ(stage_s.size(), 4u) << ref_log;
  stage_s["homing"] = 0.05;
  std::printf(
      "reference run: %zu sample lines; median stage s: move %.3f expose %.3f "
      "pipeline %.3f commit %.3f; %.1f s\n",
      csv_lines(ref_csv).size() - 1, stage_s["move"], stage_s["expose"], stage_s["pipeline"],
      stage_s["commit"], std::chrono::duration<double>(t_reference - t_start).count());

  // The same plan on a fresh state folder, killed again and again.
  DaemonDir d(sim.client_config(), "killed");
  auto goniod = d.start("killed-0.log");
  ASSERT_TRUE(goniod->running());
  const CommandResult submitted = d.gonioctl({"submit", plan, "--allow-uncalibrated", "--json"});
  ASSERT_EQ(submitted.exit_code, 0) << submitted.out;
  const auto sub = parse_json(submitted);
  ASSERT_TRUE(sub);
  const int run = (*sub)["run"].get<int>();
  ASSERT_EQ((*sub)["targets"], kTargets);

  std::mt19937 rng(seed());
  const std::vector<std::string> aims = {"move",   "expose", "commit", "move",
                                         "expose", "commit", "homing"};
  std::map<std::string, int> landed;     // the stage status showed just before each kill
  int kills = 0, committed_by_kill = 0;  // kills whose target committed before dying
  bool finished = false;
  std::string end_state;
  while (!finished) {
    httplib::Client http(goniod->url());
    http.set_connection_timeout(5s);
    http.set_read_timeout(30s);
    http.set_bearer_token_auth(d.token());
    // The run's done count when this daemon first shows it.
    int done_at_start = -1;
    const int need = kMinKills - kills;
    const std::string aim = aims[std::size_t(kills) % aims.size()];
    Seen last;
    const bool found = gonio::testing::wait_until(
        [&] {
          auto s = get_json(http, "/api/v1/status");
          if (!s) return false;
          last = seen_of(*s);
          if (!last.run_current) {
            // No current run: ended, if the store says so (else still starting).
            auto r = get_json(http, "/api/v1/runs/" + std::to_string(run));
            finished = r && (*r)["state"] != "running" && (*r)["state"] != "created";
            if (finished) end_state = (*r)["state"].get<std::string>();
            return finished;
          }
          if (done_at_start < 0) done_at_start = last.done;
          if (need <= 0) return false;  // enough kills: let the run finish
          const int remaining = kTargets - last.done;
          if (aim == "homing") return last.state == "homing" || !last.stage.empty();
          // While more kills are needed than targets remain, kill in the target measured first
          // (the one redone); otherwise let one target commit first.
          const bool wait_commit = need < remaining;
          if (wait_commit && last.done <= done_at_start) return false;
          return last.state == "running" && last.stage == aim;
        },
        120s, 1ms);
    if (finished) break;
    ASSERT_TRUE(found) << "no " << aim << " stage seen; last state " << last.state << "\n"
                       << goniod->log();
    std::uniform_real_distribution<double> delay(0, stage_s[aim]);
    std::this_thread::sleep_for(std::chrono::duration<double>(delay(rng)));
    if (auto s = get_json(http, "/api/v1/status")) last = seen_of(*s);
    ASSERT_EQ(goniod->stop(SIGKILL), 128 + SIGKILL);
    ++kills;
    const std::string where = last.stage.empty() ? last.state : last.stage;
    ++landed[where];
    goniod = d.start("killed-" + std::to_string(kills) + ".log");
    ASSERT_TRUE(goniod->running()) << goniod->log();
    // Did the target being measured commit before the kill? The new daemon's done count says.
    httplib::Client again(goniod->url());
    again.set_bearer_token_auth(d.token());
    if (auto s = get_json(again, "/api/v1/status")) {
      const Seen now = seen_of(*s);
      if (now.run_current && last.done >= 0 && now.done > last.done) ++committed_by_kill;
    }
  }
  const auto t_killed = std::chrono::steady_clock::now();
  ASSERT_EQ(end_state, "finished") << goniod->log();
  std::printf("%d kills (aimed, seed %u); status just before each:", kills, seed());
  for (const auto& [stage, n] : landed)
    std::printf(" %s %d", stage.c_str(), n);
  std::printf("; %d of them after their target's commit; killed run %.1f s\n", committed_by_kill,
              std::chrono::duration<double>(t_killed - t_reference).count());
  EXPECT_GE(kills, 20);
  EXPECT_GE(landed["move"] + landed["expose"] + landed["commit"], 12);

  // The exported sample file, byte for byte (the run id is 1 in both stores).
  ASSERT_EQ(run, 1);
  const CommandResult csv = d.gonioctl({"export", std::to_string(run), "--format", "csv"});
  ASSERT_EQ(csv.exit_code, 0) << csv.out;
  EXPECT_EQ(csv_lines(csv.out).size(), csv_lines(ref_csv).size());
  EXPECT_TRUE(csv.out == ref_csv) << "the killed run's samples differ from the reference's";
  EXPECT_EQ(goniod->stop(), 0) << goniod->log();

  // The stores, target by target.
  store::Store a = open_store(ref.store_path());
  store::Store b = open_store(d.store_path());
  auto info = b.run(run);
  ASSERT_TRUE(info) << info.error().message;
  EXPECT_EQ(info->state, store::RunState::kFinished);
  EXPECT_EQ(info->done, kTargets);
  EXPECT_EQ(info->failed, 0);
  auto ta = a.targets(1);
  auto tb = b.targets(run);
  ASSERT_TRUE(ta && tb);
  ASSERT_EQ(ta->size(), std::size_t(kTargets));
  ASSERT_EQ(tb->size(), std::size_t(kTargets));
  std::size_t rows = 0, frames = 0;
  for (int i = 0; i < kTargets; ++i) {
    const store::TargetInfo& x = (*ta)[std::size_t(i)];
    const store::TargetInfo& y = (*tb)[std::size_t(i)];
    EXPECT_EQ(y.state, store::TargetState::kDone) << i;
    EXPECT_EQ(y.attempts, 1) << i;
    EXPECT_EQ(x.spec.theta_i_deg, y.spec.theta_i_deg) << i;
    EXPECT_EQ(x.spec.theta_o_deg, y.spec.theta_o_deg) << i;
    EXPECT_EQ(x.spec.joints.light_deg, y.spec.joints.light_deg) << i;
    EXPECT_EQ(x.spec.joints.detector_deg, y.spec.joints.detector_deg) << i;
    EXPECT_EQ(x.spec.joints.tilt_deg, y.spec.joints.tilt_deg) << i;
    EXPECT_EQ(x.spec.joints.azimuth_deg, y.spec.joints.azimuth_deg) << i;
    auto sa = a.sample_rows(1, i);
    auto sb = b.sample_rows(run, i);
    ASSERT_TRUE(sa && sb);
    EXPECT_FALSE(sa->empty()) << i;
    EXPECT_EQ(sa->size(), sb->size()) << "target " << i;
    EXPECT_TRUE(*sa == *sb) << "target " << i << ": sample rows differ";
    rows += sb->size();
    auto fa = a.frames(1, i);
    auto fb = b.frames(run, i);
    ASSERT_TRUE(fa && fb);
    ASSERT_EQ(fa->size(), fb->size()) << "target " << i;
    for (std::size_t k = 0; k < fa->size(); ++k) {
      const store::FrameInfo& p = (*fa)[k];
      const store::FrameInfo& q = (*fb)[k];
      EXPECT_EQ(q.attempt, 1) << i << "/" << k;
      EXPECT_EQ(p.exposure_index, q.exposure_index) << i << "/" << k;
      EXPECT_EQ(p.exposure_us, q.exposure_us) << i << "/" << k;
      EXPECT_EQ(p.monitor_a, q.monitor_a) << i << "/" << k;
      EXPECT_EQ(p.roi, q.roi) << i << "/" << k;
      // Not the files' SHA-256: a frame's PNG names its run's uuid in a tEXt chunk (store
      // commit), so the files differ by that; their pixels must not.
      ASSERT_FALSE(p.file.empty() || q.file.empty()) << "retention keeps all frames";
      const cv::Mat pa = cv::imread(ref.store_path() + "-frames/" + p.file, cv::IMREAD_UNCHANGED);
      const cv::Mat pb = cv::imread(d.store_path() + "-frames/" + q.file, cv::IMREAD_UNCHANGED);
      ASSERT_FALSE(pa.empty() || pb.empty()) << p.file << " " << q.file;
      ASSERT_EQ(pa.type(), CV_16UC1);
      ASSERT_EQ(pa.size(), pb.size()) << "target " << i << " frame " << k;
      EXPECT_EQ(cv::countNonZero(pa != pb), 0) << "target " << i << " frame " << k;
      ++frames;
    }
  }
  auto problems = b.verify(run);
  ASSERT_TRUE(problems) << problems.error().message;
  EXPECT_TRUE(problems->empty()) << problems->size() << " frame files do not match their rows";
  std::printf(
      "%zu sample rows and %zu frames in %d targets equal to the reference's; total "
      "%.1f s\n",
      rows, frames, kTargets,
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count());
}

}  // namespace
}  // namespace gonio::e2e
