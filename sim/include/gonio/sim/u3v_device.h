// U3vDevice: a generic USB3 Vision device on the wire, over u3v::SocketDeviceEndpoint.
//
// It serves GenCP READMEM/WRITEMEM on a register space laid out as
//   0x00000000 ABRM (u3v/registers.h), filled from the description;
//   kSbrmAddress  SBRM: one stream channel, SIRM present, no EIRM (events unsupported);
//   kSirmAddress  SIRM: the host writes the transfer layout and the enable bit;
//   kManifestAddress the manifest table, one entry pointing at
//   kGenicamAddress  the GenICam file (XML or zip bytes, as given);
// and, anywhere else, the register hooks a device model adds (the simulated camera's
// features: a callback table by address range). Everything else answers
// GENCP_INVALID_ADDRESS; writes to read-only registers GENCP_WRITE_PROTECT; writes whose
// address or length is not a multiple of 4 GENCP_BAD_ALIGNMENT; SIRM sizes that are not a
// multiple of the payload alignment U3V_SI_PAYLOAD_SIZE_NOT_ALIGNED; enabling the stream
// with a layout that cannot carry the required payload U3V_SI_REGISTERS_INCONSISTENT; a
// request longer than the maximum command/ack transfer GENCP_INVALID_PARAMETER. A hook with
// a duration answers PENDING_ACK first, then completes after that long (simulated work).
//
// send_frame() queues a frame; a stream thread sends it, while the stream is enabled, as a
// leader, payload transfers of the sizes the host configured in SIRM and a trailer, block
// ids counting from 0 at each enable. A frame larger than the layout is cut and its trailer
// says U3V_DATA_OVERRUN. Faults for tests corrupt the next ack(s) or the next frame.
//
// Threads: one serves the control connection (accepting one host at a time, again after it
// leaves), one sends the stream; every public member may be called from any thread. Hooks
// run on the control thread.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "gonio/common/error.h"
#include "gonio/u3v/socket_transport.h"

namespace gonio::sim {

struct U3vDeviceDescription {
  std::string manufacturer = "gonio";
  std::string model = "U3V device";
  std::string family = "gonio-sim";
  std::string device_version = "1.0";
  std::string manufacturer_info;
  std::string serial_number = "SIM0001";
  std::string user_defined_name;
  std::vector<std::uint8_t> genicam;  // the GenICam file as served: XML text or a zip
  bool genicam_zipped = false;
  std::uint8_t genicam_version_major = 1;
  std::uint8_t genicam_version_minor = 0;
  std::uint16_t genicam_version_subminor = 0;
  std::uint32_t max_response_time_ms = 200;
  std::uint32_t max_command_transfer = 1024;  // whole packet, bytes
  std::uint32_t max_ack_transfer = 1024;
  std::uint32_t payload_alignment = 8;  // bytes, a power of two
  std::uint64_t required_payload_size = 0;
  bool written_length = true;  // WRITEMEM_ACK carries the length written
};

// A device-specific register range. `read` fills `out` (offset from `address`) and returns
// a GenCP status; `write` takes the data. A missing callback answers GENCP_ACCESS_DENIED
// for reads and GENCP_WRITE_PROTECT for writes. `duration` > 0 makes the device answer
// PENDING_ACK and complete the command that much later.
struct U3vRegisterHook {
  std::uint64_t address = 0;
  std::uint64_t size = 0;
  std::function<std::uint16_t(std::uint64_t offset, std::span<std::uint8_t> out)> read;
  std::function<std::uint16_t(std::uint64_t offset, std::span<const std::uint8_t> data)> write;
  std::chrono::milliseconds duration{0};
};

struct U3vStreamFrame {
  std::vector<std::uint8_t> pixels;  // lines of padding_x bytes at the end each, if any
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::uint32_t offset_x = 0;
  std::uint32_t offset_y = 0;
  std::uint32_t pixel_format = 0;
  std::uint16_t padding_x = 0;
  std::uint64_t timestamp = 0;  // device ns; 0: the device clock at sending
};

enum class U3vAckFault {
  kNone,
  kWrongPrefix,     // prefix is not "U3VC"
  kWrongRequestId,  // request id of another command
  kShortPacket,     // only 6 bytes of the ack
  kBadLengthField,  // SCD length field 4 more than sent
  kOversized,       // the ack followed by more than the maximum ack transfer of junk
  kNoReply,         // the command is swallowed
  kLateReply,       // the ack comes max response time + 300 ms late
};

enum class U3vStreamFault {
  kNone,
  kTrailerErrorStatus,  // trailer status U3V_DATA_DISCARDED
  kMissingTrailer,      // no trailer
  kMissingLeader,       // no leader
  kTruncatedPayload,    // last payload transfer cut by half, trailer honest about it
  kRepeatBlockId,       // the block id of the previous frame again
  kTrailerBlockId,      // trailer with another block id than the leader
};

class U3vDevice {
 public:
  static inline constexpr std::uint64_t kSbrmAddress = 0x10000;
  static inline constexpr std::uint64_t kSirmAddress = 0x20000;
  static inline constexpr std::uint64_t kManifestAddress = 0x30000;
  static inline constexpr std::uint64_t kGenicamAddress = 0x100000;
  // Device-specific registers (hooks) must lie at or above this address, outside the above.
  static inline constexpr std::uint64_t kUserRegistersStart = 0x10000000;

  // Listens on `paths` and starts serving; hooks are given here, the table is fixed.
  static Result<std::unique_ptr<U3vDevice>> start(const u3v::SocketPaths& paths,
                                                  U3vDeviceDescription description,
                                                  std::vector<U3vRegisterHook> hooks = {});
  ~U3vDevice();
  U3vDevice(const U3vDevice&) = delete;
  U3vDevice& operator=(const U3vDevice&) = delete;

  // Queues a frame; kNotReady when no host has enabled the stream.
  Result<void> send_frame(U3vStreamFrame frame);
  // Waits until every queued frame has been sent (or dropped); false on timeout.
  bool wait_stream_idle(std::chrono::milliseconds timeout);
  // A device model changes it with the ROI or pixel format (SIRM Required Payload Size).
  void set_required_payload_size(std::uint64_t bytes);

  void inject_ack_fault(U3vAckFault fault, int times = 1);
  void inject_stream_fault(U3vStreamFault fault);
  // Closes the host's connections, as an unplugged cable; the device then waits for a host.
  void disconnect_host();

  bool host_connected() const;
  bool stream_enabled() const;
  std::uint64_t commands_served() const { return commands_served_.load(); }
  const u3v::SocketPaths& paths() const;

 private:
  U3vDevice(std::unique_ptr<u3v::SocketDeviceEndpoint> endpoint, U3vDeviceDescription description,
            std::vector<U3vRegisterHook> hooks);
  void serve();
  void stream();
  void handle(std::span<const std::uint8_t> packet);
  void reply(std::vector<std::uint8_t> ack);
  std::uint16_t read_registers(std::uint64_t address, std::span<std::uint8_t> out);
  std::uint16_t write_registers(std::uint64_t address, std::span<const std::uint8_t> data);
  std::uint16_t write_sirm(std::uint64_t offset, std::span<const std::uint8_t> data);
  const U3vRegisterHook* find_hook(std::uint64_t address, std::uint64_t size) const;
  void send_one(const U3vStreamFrame& frame, U3vStreamFault fault);
  std::uint64_t now_ns() const;

  std::unique_ptr<u3v::SocketDeviceEndpoint> endpoint_;
  U3vDeviceDescription description_;
  std::vector<U3vRegisterHook> hooks_;
  const std::chrono::steady_clock::time_point epoch_ = std::chrono::steady_clock::now();

  mutable std::mutex mutex_;  // the register images, faults, the frame queue
  std::condition_variable stream_cv_;
  std::vector<std::uint8_t> abrm_;
  std::vector<std::uint8_t> sbrm_;
  std::vector<std::uint8_t> sirm_;
  std::vector<std::uint8_t> manifest_;
  std::deque<U3vStreamFrame> frames_;
  bool sending_ = false;
  std::uint64_t next_block_id_ = 0;
  U3vAckFault ack_fault_ = U3vAckFault::kNone;
  int ack_fault_times_ = 0;
  U3vStreamFault stream_fault_ = U3vStreamFault::kNone;

  std::atomic<bool> running_{true};
  std::atomic<bool> drop_requested_{false};
  std::atomic<bool> connected_{false};
  std::atomic<std::uint64_t> commands_served_{0};
  std::thread serve_thread_;
  std::thread stream_thread_;
};

}  // namespace gonio::sim
