// ModbusAxis and ModbusBus against the simulator's Modbus server over real transports
// (loopback TCP and a pty for RTU), with the reference map and the Oriental Motor AZ map.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "modbus_fixture.h"
#include "test_env.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;
using testing::ModbusSim;
using testing::wait_until;
using Transport = ModbusSim::Transport;

constexpr auto kWait = std::chrono::seconds(10);

bool wait_status(drivers::ModbusAxis& axis,
                 const std::function<bool(const drivers::AxisStatus&)>& f) {
  return wait_until(
      [&] {
        auto s = axis.status();
        return s && f(*s);
      },
      kWait);
}

struct Case {
  Transport transport;
  std::string map;
};
std::string case_name(const ::testing::TestParamInfo<Case>& info) {
  std::string name = (info.param.transport == Transport::kTcp ? "Tcp_" : "Rtu_") + info.param.map;
  std::replace(name.begin(), name.end(), '-', '_');
  return name;
}

class ModbusAxisTest : public ::testing::TestWithParam<Case> {
 protected:
  ModbusAxisTest() : sim_(GetParam().transport, {{1, GetParam().map, {}}}) {}
  ModbusSim sim_;
};

TEST_P(ModbusAxisTest, HomesMovesAndReadsBack) {
  auto axis = sim_.make_axis(sim_.make_bus(), 1);
  auto s = axis->status();
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_FALSE(s->homed);
  ASSERT_TRUE(axis->enable(true));
  // No move before homing: the controller refuses (exception 04).
  auto early = axis->start_move(10, {20, 40});
  ASSERT_FALSE(early);
  EXPECT_EQ(early.error().code, ErrorCode::kRefused);
  EXPECT_THAT(early.error().message, HasSubstr("axis light"));

  ASSERT_TRUE(axis->start_home());
  ASSERT_TRUE(wait_status(*axis, [](const auto& st) { return st.homed && !st.moving; }));
  ASSERT_TRUE(axis->start_move(12.345, {20, 40}));
  ASSERT_TRUE(wait_status(*axis, [](const auto& st) { return st.in_position && !st.moving; }));
  s = axis->status();
  ASSERT_TRUE(s);
  EXPECT_NEAR(s->encoder_deg, 12.345, 0.0025);
  EXPECT_NEAR(s->commanded_deg, 12.345, 1e-9);
  EXPECT_FALSE(s->fault);
}

TEST_P(ModbusAxisTest, StopMidMoveHoldsShortOfTarget) {
  auto axis = sim_.make_axis(sim_.make_bus(), 1);
  ASSERT_TRUE(axis->enable(true));
  ASSERT_TRUE(axis->start_home());
  ASSERT_TRUE(wait_status(*axis, [](const auto& st) { return st.homed && !st.moving; }));
  ASSERT_TRUE(axis->start_move(100, {20, 40}));
  ASSERT_TRUE(wait_status(*axis, [](const auto& st) { return st.encoder_deg > 5; }));
  ASSERT_TRUE(axis->stop());
  ASSERT_TRUE(wait_status(*axis, [](const auto& st) { return !st.moving; }));
  auto s = axis->status();
  ASSERT_TRUE(s);
  EXPECT_LT(s->encoder_deg, 60);
  EXPECT_FALSE(s->in_position);
  // A new move is accepted after the stop.
  ASSERT_TRUE(axis->start_move(0, {20, 40}));
  ASSERT_TRUE(wait_status(*axis, [](const auto& st) { return st.in_position && !st.moving; }));
}

TEST_P(ModbusAxisTest, StallBecomesAFaultWithItsCause) {
  auto axis = sim_.make_axis(sim_.make_bus(), 1);
  ASSERT_TRUE(axis->enable(true));
  ASSERT_TRUE(axis->start_home());
  ASSERT_TRUE(wait_status(*axis, [](const auto& st) { return st.homed && !st.moving; }));
  sim_.model().inject_stall();
  ASSERT_TRUE(axis->start_move(30, {20, 40}));
  ASSERT_TRUE(wait_status(*axis, [](const auto& st) { return st.fault; }));
  auto s = axis->status();
  ASSERT_TRUE(s);
  EXPECT_TRUE(s->following_error);
  EXPECT_FALSE(s->fault_text.empty());
  sim_.model().clear_injections();
  ASSERT_TRUE(axis->reset_fault());
  ASSERT_TRUE(wait_status(*axis, [](const auto& st) { return !st.fault; }));
}

// Whether the controller says which limit switch tripped: the reference map has a status
// bit for each; the Oriental AZ raises one alarm code (0x66) for both.
bool tells_limit_sides(const std::string& map_name) {
  auto map = drivers::RegisterMap::load(map_name);
  EXPECT_TRUE(map) << map.error().message;
  const drivers::StatusBits& sb = map->status_bits();
  return (sb.limit_positive && sb.limit_negative) ||
         map->fault_code_for("limit_positive") != map->fault_code_for("limit_negative");
}

// Runs into a limit switch 5° from home in the direction of `sign` and returns the status.
drivers::AxisStatus run_into_limit(ModbusSim& sim, drivers::ModbusAxis& axis, double sign) {
  EXPECT_TRUE(axis.enable(true));
  EXPECT_TRUE(axis.start_home());
  EXPECT_TRUE(wait_status(axis, [](const auto& st) { return st.homed && !st.moving; }));
  sim.model().inject_limit_after(sign * 5000);
  EXPECT_TRUE(axis.start_move(sign * 20, {20, 40}));
  EXPECT_TRUE(wait_status(axis, [](const auto& st) { return st.fault; }));
  auto s = axis.status();
  if (!s) {
    ADD_FAILURE() << s.error().message;
    return {};
  }
  EXPECT_NEAR(s->encoder_deg, sign * 5, 0.05);
  return *s;
}

TEST_P(ModbusAxisTest, LimitSwitchStopsTheAxisWithAFault) {
  auto axis = sim_.make_axis(sim_.make_bus(), 1);
  const drivers::AxisStatus s = run_into_limit(sim_, *axis, +1);
  EXPECT_TRUE(s.fault);
  EXPECT_FALSE(s.limit_negative);
  if (tells_limit_sides(GetParam().map)) {
    EXPECT_TRUE(s.limit_positive);
    EXPECT_FALSE(s.limit_side_unknown);
  } else {
    EXPECT_FALSE(s.limit_positive);
    EXPECT_TRUE(s.limit_side_unknown);
    EXPECT_THAT(s.fault_text, HasSubstr("limit switch (side unknown)"));
  }
}

// Defect B: a negative overtravel is never reported as the positive limit switch.
TEST_P(ModbusAxisTest, NegativeLimitIsNotReportedAsThePositiveOne) {
  auto axis = sim_.make_axis(sim_.make_bus(), 1);
  const drivers::AxisStatus s = run_into_limit(sim_, *axis, -1);
  EXPECT_TRUE(s.fault);
  EXPECT_FALSE(s.limit_positive);
  if (tells_limit_sides(GetParam().map)) {
    EXPECT_TRUE(s.limit_negative);
    EXPECT_FALSE(s.limit_side_unknown);
  } else {
    EXPECT_FALSE(s.limit_negative);
    EXPECT_TRUE(s.limit_side_unknown);
    EXPECT_EQ(s.fault_text, "hardware overtravel: limit switch (side unknown)");
  }
}

TEST_P(ModbusAxisTest, EmergencyStopHaltsAndFaults) {
  auto axis = sim_.make_axis(sim_.make_bus(), 1);
  ASSERT_TRUE(axis->enable(true));
  ASSERT_TRUE(axis->start_home());
  ASSERT_TRUE(wait_status(*axis, [](const auto& st) { return st.homed && !st.moving; }));
  ASSERT_TRUE(axis->start_move(150, {20, 40}));
  ASSERT_TRUE(wait_status(*axis, [](const auto& st) { return st.encoder_deg > 5; }));
  ASSERT_TRUE(axis->emergency_stop());
  ASSERT_TRUE(wait_status(*axis, [](const auto& st) { return !st.moving; }));
  auto s = axis->status();
  ASSERT_TRUE(s);
  EXPECT_LT(s->encoder_deg, 40);
  EXPECT_FALSE(s->in_position);
}

INSTANTIATE_TEST_SUITE_P(Maps, ModbusAxisTest,
                         ::testing::Values(Case{Transport::kTcp, "ref4"},
                                           Case{Transport::kRtu, "ref4"},
                                           Case{Transport::kTcp, "oriental-az"},
                                           Case{Transport::kRtu, "oriental-az"}),
                         case_name);

// ---- Bus faults -------------------------------------------------------------------------

class ModbusFaultTest : public ::testing::TestWithParam<Transport> {
 protected:
  ModbusFaultTest() : sim_(GetParam(), {{1, "ref4", {}}, {2, "ref4", {}}}) {}
  ModbusSim sim_;
};

TEST_P(ModbusFaultTest, ReplyDelayWithinTheTimeoutIsFine) {
  auto bus = sim_.make_bus();
  auto axis = sim_.make_axis(bus, 1);
  sim_.server().faults().delay_ms = 40;  // response timeout is 100 ms
  auto s = axis->status();
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(bus->stats().retries, 0u);
}

TEST_P(ModbusFaultTest, DroppedRepliesAreRetried) {
  auto bus = sim_.make_bus();
  auto axis = sim_.make_axis(bus, 1);
  sim_.server().faults().drop_next = 2;
  auto s = axis->status();
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(bus->stats().retries, 2u);
}

TEST_P(ModbusFaultTest, BusyExceptionsAreRetried) {
  auto bus = sim_.make_bus();
  auto axis = sim_.make_axis(bus, 1);
  sim_.server().faults().exception_next = 2;
  ASSERT_TRUE(axis->status());
  EXPECT_EQ(bus->stats().retries, 2u);
}

TEST_P(ModbusFaultTest, PersistentSilenceIsATimeoutNamingBusAndAxis) {
  auto bus = sim_.make_bus();
  auto axis = sim_.make_axis(bus, 1);
  sim_.server().faults().drop_next = 100;
  auto s = axis->status();
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kTimeout);
  EXPECT_THAT(s.error().message, HasSubstr("axis light"));
  EXPECT_THAT(s.error().message, HasSubstr("bus test"));
  EXPECT_THAT(s.error().message, HasSubstr("unit 1"));
  EXPECT_THAT(s.error().message, HasSubstr("after 3 retries"));
  EXPECT_EQ(bus->stats().retries, 3u);
}

TEST_P(ModbusFaultTest, IllegalAddressIsRefusedAtOnce) {
  auto bus = sim_.make_bus();
  auto r = bus->read(1, 0x0100, 2, "read beyond the map");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kRefused);
  EXPECT_THAT(r.error().message, HasSubstr("Illegal data address"));
  EXPECT_EQ(bus->stats().retries, 0u);
  // A write to a read-only register is refused the same way.
  auto w = bus->write_one(1, 0x0007, 1, "write STATUS");
  ASSERT_FALSE(w);
  EXPECT_EQ(w.error().code, ErrorCode::kRefused);
}

TEST_P(ModbusFaultTest, UnitsShareOneBus) {
  auto bus = sim_.make_bus();
  auto a = sim_.make_axis(bus, 1, 0, "light");
  auto b = sim_.make_axis(bus, 2, 1, "detector");
  ASSERT_TRUE(a->enable(true));
  ASSERT_TRUE(b->enable(true));
  ASSERT_TRUE(a->start_home());
  ASSERT_TRUE(wait_status(*a, [](const auto& st) { return st.homed && !st.moving; }));
  auto sb = b->status();
  ASSERT_TRUE(sb);
  EXPECT_FALSE(sb->homed);  // only unit 1 was homed
}

// The sweep's failure mode (issue 6): a share of the replies comes late, after the client has
// given up on them, or spoilt. Each read asks for two registers of the same unit at one of
// three addresses holding different values, so a stale reply taken for the next request's
// answer (same unit, function and length: RTU has nothing else to tell them apart) would show
// as a wrong value. Late replies fall between one and two response timeouts (100 ms), the
// window the bus drains after a failed attempt.
TEST_P(ModbusFaultTest, LateAndSpoiltRepliesNeverAnswerAnotherRequest) {
  auto bus = sim_.make_bus();
  const std::uint16_t values[3][2] = {{0x0001, 0x1111}, {0x0002, 0x2222}, {0x0003, 0x3333}};
  for (int r = 0; r < 3; ++r)
    ASSERT_TRUE(bus->write(1, static_cast<std::uint16_t>(2 * r), values[r], "set up"));
  sim::BusFaults& f = sim_.server().faults();
  f.late_ms = 150;
  f.random_seed = 7;
  f.random_per_million = 100'000;  // 10 % faulty: 5 % late, 5 % spoilt
  ++f.random_generation;
  constexpr int kReads = 240;
  int wrong = 0;
  for (int i = 0; i < kReads; ++i) {
    const int r = i % 3;
    auto got = bus->read(1, static_cast<std::uint16_t>(2 * r), 2, "read back");
    ASSERT_TRUE(got) << "read " << i << ": " << got.error().message;
    if ((*got)[0] != values[r][0] || (*got)[1] != values[r][1]) ++wrong;
  }
  f.random_per_million = 0;
  EXPECT_EQ(wrong, 0);
  const std::uint64_t late = sim_.server().stats().late_replies.load();
  const std::uint64_t spoilt = sim_.server().stats().spoilt_replies.load();
  // About 12 of each in 240 (binomial, σ ≈ 3.4); the faults must have happened, and each cost
  // one retry (a retry can itself draw a fault: at least as many retries as faults).
  EXPECT_GE(late, 3u);
  EXPECT_GE(spoilt, 3u);
  EXPECT_GE(bus->stats().retries, late + spoilt);
}

INSTANTIATE_TEST_SUITE_P(Transports, ModbusFaultTest,
                         ::testing::Values(Transport::kTcp, Transport::kRtu),
                         [](const auto& param_info) {
                           return std::string(param_info.param == Transport::kTcp ? "Tcp" : "Rtu");
                         });

TEST(ModbusRtuFault, BadCrcIsRetried) {
  ModbusSim sim(Transport::kRtu, {{1, "ref4", {}}});
  auto bus = sim.make_bus();
  auto axis = sim.make_axis(bus, 1);
  sim.server().faults().bad_crc_next = 2;
  auto s = axis->status();
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(bus->stats().retries, 2u);
}

TEST(ModbusTcpFault, LostLinkIsReopenedWithBoundedBackoff) {
  ModbusSim sim(Transport::kTcp, {{1, "ref4", {}}});
  auto bus = sim.make_bus();
  auto axis = sim.make_axis(bus, 1);
  ASSERT_TRUE(axis->status());
  sim.server().faults().disconnected = true;
  // While the server is gone, a request fails after bounded reconnect attempts.
  const auto t0 = std::chrono::steady_clock::now();
  auto down = axis->status();
  const auto took = std::chrono::steady_clock::now() - t0;
  ASSERT_FALSE(down);
  EXPECT_EQ(down.error().code, ErrorCode::kIo);
  EXPECT_THAT(down.error().message, HasSubstr("cannot connect"));
  EXPECT_THAT(down.error().message, HasSubstr("gave up after"));
  EXPECT_LT(took, std::chrono::seconds(5));
  // When it is back, the next request reconnects by itself.
  sim.server().faults().disconnected = false;
  ASSERT_TRUE(wait_until([&] { return axis->status().has_value(); }, kWait));
  EXPECT_GE(bus->stats().reconnects, 1u);
}

// Defect D: while one transaction waits out its reconnect back-off, the bus is free: a
// write from another thread (an emergency stop) goes through at once instead of waiting
// for the whole back-off. The back-off is made far longer than anything else here, so the
// assertion is on the order of events, not on a tight time.
TEST(ModbusTcpFault, BackoffLeavesTheBusToAnotherThread) {
  ModbusSim sim(Transport::kTcp, {{1, "ref4", {}}});
  sim.bus_config().reconnect_initial_s = 4.0;
  sim.bus_config().reconnect_max_s = 4.0;
  sim.bus_config().reconnect_attempts = 2;
  auto bus = sim.make_bus();
  sim.server().faults().disconnected = true;
  ASSERT_TRUE(wait_until([&] { return !sim.server().listening(); }, kWait));

  std::atomic<bool> poll_done{false};
  Result<std::vector<std::uint16_t>> polled;
  std::thread poller([&] {
    polled = bus->read(1, 0x0007, 1, "read status");
    poll_done = true;
  });
  // Its first connection attempt was refused: the poller is in its back-off now.
  ASSERT_TRUE(wait_until([&] { return bus->stats().connect_failures >= 1; }, kWait));
  sim.server().faults().disconnected = false;
  ASSERT_TRUE(wait_until([&] { return sim.server().listening(); }, kWait));
  auto stop = bus->write_one(1, 0x0006, 0x0020, "emergency stop");  // CONTROL: QUICK_STOP
  const bool poll_was_done = poll_done;
  poller.join();
  ASSERT_TRUE(stop) << stop.error().message;
  EXPECT_FALSE(poll_was_done) << "the write waited for the other thread's back-off";
  // After its back-off the poller uses the connection the write made.
  EXPECT_TRUE(polled) << polled.error().message;
  EXPECT_EQ(bus->stats().connect_failures, 1u);
}

// Defect C: an RTU line is opened exclusively (flock), like every serial port of gonio.
TEST(ModbusRtuBus, SecondOpenerOfTheLineIsRefusedAsBusy) {
  ModbusSim sim(Transport::kRtu, {{1, "ref4", {}}});
  auto first = sim.make_bus();
  ASSERT_TRUE(first->read(1, 0x0007, 1, "read status"));
  auto second = sim.make_bus();
  auto r = second->read(1, 0x0007, 1, "read status");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kIo);
  EXPECT_THAT(r.error().message, HasSubstr("port busy (locked by another process)"));
  EXPECT_THAT(r.error().message, HasSubstr("modbus-rtu " + sim.server().rtu_path()));
  EXPECT_THAT(r.error().message, HasSubstr("(bus test)"));
  EXPECT_EQ(second->stats().reconnects, 0u);  // busy is not retried with back-off
  // Free again once the first has let go.
  first->close();
  auto again = second->read(1, 0x0007, 1, "read status");
  EXPECT_TRUE(again) << again.error().message;
}

TEST(ModbusTcpFault, AbsentUnitIsAGatewayErrorNotAHang) {
  ModbusSim sim(Transport::kTcp, {{1, "ref4", {}}});
  auto bus = sim.make_bus();
  auto r = bus->read(9, 0, 2, "read unit 9");
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("unit 9"));
}

}  // namespace
}  // namespace gonio
