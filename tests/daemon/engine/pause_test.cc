// Pause and resume on gonio-sim (Bluesky's users' bug reports are about resume repeating or
// skipping a point): a pause at every target boundary of a small plan, each resumed, neither
// skips nor repeats a target; a pause at once interrupts the target being measured, which is
// measured again from its move and committed once; abort and the emergency stop.
#include <gtest/gtest.h>

#include <cstdio>

#include "engine_fixture.h"

namespace gonio::engine {
namespace {

using namespace testing;
using EnginePause = CalibratedEngine;

// Each target committed exactly once, in the planned order, at its first attempt.
void expect_each_target_once(RunEngine& engine, std::int64_t run, int targets,
                             std::uint64_t since) {
  store::Store s = open_reader(engine);
  auto info = s.run(run);
  ASSERT_TRUE(info);
  EXPECT_EQ(info->state, store::RunState::kFinished);
  EXPECT_EQ(info->done, targets);
  auto list = s.targets(run);
  ASSERT_TRUE(list);
  for (const store::TargetInfo& t : *list) {
    EXPECT_EQ(t.state, store::TargetState::kDone) << t.index;
    EXPECT_EQ(t.attempts, 1) << t.index;
    auto frames = s.frames(run, t.index);
    ASSERT_TRUE(frames);
    for (const store::FrameInfo& f : *frames)
      EXPECT_EQ(f.attempt, 1) << t.index;
    EXPECT_FALSE(good_samples(s, run, t.index).empty()) << t.index;
  }
  std::vector<int> committed;
  for (const Event& e : engine.events().since(since, 100000))
    if (e.kind == "progress" && e.run == run) committed.push_back(*e.target);
  std::vector<int> expected(static_cast<std::size_t>(targets));
  for (int i = 0; i < targets; ++i)
    expected[std::size_t(i)] = i;
  EXPECT_EQ(committed, expected) << "a target skipped, repeated or out of order";
}

TEST_F(EnginePause, AtEveryTargetBoundaryNeitherSkipsNorRepeats) {
  auto run = engine->submit(request(grid_plan("pauses", 40), "p.toml"));
  ASSERT_TRUE(run) << run.error().message;
  const int n = run->targets;
  ASSERT_EQ(n, 6);
  int pauses = 0;
  std::vector<int> done_at_pause;
  auto ended = [&] { return wait_run_end(*engine, run->run, 0ms).has_value(); };
  for (int guard = 0; guard < 3 * n; ++guard) {
    // Running (first start, or after the resume): ask for a pause at the next boundary.
    if (!gonio::testing::wait_until(
            [&] { return engine->status().state == EngineState::kRunning || ended(); }, 30s, 1ms))
      FAIL() << "never running again";
    if (ended()) break;
    auto paused = engine->pause(PauseMode::kAtBoundary);
    if (!paused) {
      // The run finished between the two looks.
      EXPECT_EQ(paused.error().code, ErrorCode::kNotReady);
      break;
    }
    ASSERT_TRUE(gonio::testing::wait_until(
        [&] { return engine->status().state == EngineState::kPaused || ended(); }, 60s, 1ms));
    const Status s = engine->status();
    if (ended()) break;
    ++pauses;
    done_at_pause.push_back(s.run->done);
    EXPECT_FALSE(s.run->current) << "paused at a boundary: no target in progress";
    // The store says paused too (a restart would not move).
    {
      store::Store reader = open_reader(*engine);
      EXPECT_EQ(reader.run(run->run)->state, store::RunState::kPaused);
    }
    // A second pause is refused; resume continues.
    auto again = engine->pause(PauseMode::kAtBoundary);
    EXPECT_FALSE(again);
    ASSERT_TRUE(engine->resume());
  }
  ASSERT_TRUE(wait_run_end(*engine, run->run));
  std::printf("%d pauses, done at each: ", pauses);
  for (int d : done_at_pause)
    std::printf("%d ", d);
  std::printf("\n");
  EXPECT_GE(pauses, n - 1);
  // Between two pauses exactly one target was committed (or none, when the pause came
  // before the first target began): never two.
  for (std::size_t k = 1; k < done_at_pause.size(); ++k)
    EXPECT_LE(done_at_pause[k] - done_at_pause[k - 1], 1);
  expect_each_target_once(*engine, run->run, n, before);
}

TEST_F(EnginePause, NowInterruptsTheTargetWhichIsMeasuredAgainOnce) {
  auto run = engine->submit(request(grid_plan("now", 40), "now.toml"));
  ASSERT_TRUE(run) << run.error().message;
  // Target 2 on its way (its move): pause at once.
  ASSERT_TRUE(gonio::testing::wait_until(
      [&] {
        const Status s = engine->status();
        return s.run && s.run->current && s.run->current->index == 2 &&
               s.run->current->stage == TargetStage::kMove;
      },
      60s, 0ms));
  ASSERT_TRUE(engine->pause(PauseMode::kNow));
  ASSERT_TRUE(gonio::testing::wait_until(
      [&] { return engine->status().state == EngineState::kPaused; }, 30s, 1ms));
  const Status paused = engine->status();
  ASSERT_TRUE(paused.run);
  EXPECT_EQ(paused.run->done, 2);
  EXPECT_FALSE(paused.run->current);
  // Nothing of the interrupted target was stored.
  {
    store::Store s = open_reader(*engine);
    auto targets = s.targets(run->run);
    ASSERT_TRUE(targets);
    EXPECT_EQ((*targets)[2].state, store::TargetState::kPending);
    EXPECT_EQ((*targets)[2].attempts, 0);
    EXPECT_TRUE(s.frames(run->run, 2)->empty());
  }
  bool interrupted = false;
  for (const Event& e : engine->events().since(before, 100000))
    interrupted = interrupted || (e.kind == "log" && e.target == 2 &&
                                  e.message.find("event=target_interrupted") == 0);
  EXPECT_TRUE(interrupted) << "target 2 was not interrupted";
  // The axes stopped where they were (not the target's pose) and the drives are not faulted.
  auto devices = engine->devices();
  ASSERT_TRUE(devices);
  for (const DeviceInfo& d : *devices)
    EXPECT_EQ(d.state.substr(0, 2), "ok") << d.name;
  ASSERT_TRUE(engine->resume());
  ASSERT_TRUE(wait_run_end(*engine, run->run));
  expect_each_target_once(*engine, run->run, run->targets, before);
}

TEST_F(EnginePause, AbortStopsTheRunKeepsWhatWasCommittedAndStartsTheNext) {
  auto a = engine->submit(request(grid_plan("aborted", 60), "a.toml"));
  auto b = engine->submit(request(grid_plan("next", 0), "b.toml"));
  auto c = engine->submit(request(grid_plan("dropped", 0), "c.toml"));
  ASSERT_TRUE(a && b && c);
  ASSERT_TRUE(
      wait_event(*engine, "progress", before, [&](const Event& e) { return e.run == a->run; }));
  // A queued run aborted by its id; then the current one.
  ASSERT_TRUE(engine->abort(c->run));
  EXPECT_FALSE(engine->abort(c->run));  // not queued any more
  ASSERT_TRUE(engine->abort());
  ASSERT_TRUE(run_ends_as(*engine, a->run, "aborted"));
  const auto next = wait_run_end(*engine, b->run);
  ASSERT_TRUE(next);
  EXPECT_TRUE(is_run_event(*next, "finished"));
  store::Store s = open_reader(*engine);
  auto ia = s.run(a->run);
  ASSERT_TRUE(ia);
  EXPECT_EQ(ia->state, store::RunState::kAborted);
  EXPECT_GE(ia->done, 1);
  EXPECT_LT(ia->done, a->targets);
  for (int t = 0; t < ia->done; ++t)
    EXPECT_FALSE(good_samples(s, a->run, t).empty());
  EXPECT_EQ(s.run(c->run)->state, store::RunState::kAborted);
  EXPECT_EQ(s.run(c->run)->done, 0);
  EXPECT_EQ(s.run(b->run)->state, store::RunState::kFinished);
  // Nothing runs, the shutter is closed.
  ASSERT_TRUE(gonio::testing::wait_until(
      [&] { return engine->status().state == EngineState::kIdle; }, 10s));
  const std::string light = rig.sim().control("light status");
  EXPECT_NE(light.find("shutter=closed"), std::string::npos) << light;
}

TEST_F(EnginePause, EmergencyStopFaultsUntilResetAndTheRunResumesAfterHoming) {
  auto run = engine->submit(request(grid_plan("estop", 40), "e.toml"));
  ASSERT_TRUE(run);
  // Stopped once target 0 is committed, in whatever stage of a later target the engine is
  // (mostly its move): waiting for the move stage of one target, a window of about 90 ms,
  // missed it once in the sanitiser build on a loaded machine while the run ran to its end.
  ASSERT_TRUE(gonio::testing::wait_until(
      [&] {
        const Status s = engine->status();
        return s.run && s.run->current && s.run->current->index >= 1;
      },
      60s, 0ms));
  ASSERT_TRUE(engine->emergency_stop());
  // Faulted at once, from the calling thread; the shutter closed.
  EXPECT_EQ(engine->status().state, EngineState::kFaulted);
  EXPECT_EQ(engine->status().fault, "emergency stop");
  const std::string light = rig.sim().control("light status");
  EXPECT_NE(light.find("shutter=closed"), std::string::npos) << light;
  // The worker parks the run in the store (a restart would not move it).
  ASSERT_TRUE(gonio::testing::wait_until(
      [&] {
        store::Store s = open_reader(*engine);
        return s.run(run->run)->state == store::RunState::kPaused;
      },
      30s, 5ms));
  // Faulted refuses what would move.
  EXPECT_EQ(engine->submit(request(grid_plan("x"), "x.toml")).error().code, ErrorCode::kNotReady);
  EXPECT_EQ(engine->move(joints_request({0, -30, 0, 0})).error().code, ErrorCode::kNotReady);
  EXPECT_EQ(engine->resume().error().code, ErrorCode::kNotReady);
  EXPECT_EQ(engine->status().state, EngineState::kFaulted);
  ASSERT_TRUE(engine->reset());
  EXPECT_EQ(engine->status().state, EngineState::kPaused);
  EXPECT_FALSE(engine->reset());
  ASSERT_TRUE(engine->resume());
  ASSERT_TRUE(run_ends_as(*engine, run->run));
  bool homed_again = false;
  for (const Event& e : engine->events().since(before, 100000))
    homed_again = homed_again || (e.kind == "state" && e.data["to"] == "homing");
  EXPECT_TRUE(homed_again);
  expect_each_target_once(*engine, run->run, run->targets, before);
}

}  // namespace
}  // namespace gonio::engine
