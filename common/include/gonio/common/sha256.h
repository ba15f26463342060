// SHA-256 (FIPS 180-4), for the checksums of frame files and the hash of a run's plan,
// computed by Nettle (Debian's nettle-dev), which this header keeps out of its users' sight.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

struct sha256_ctx;  // Nettle's state (nettle/sha2.h)

namespace gonio {

class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(Sha256&&) noexcept;
  Sha256& operator=(Sha256&&) noexcept;
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;

  void update(std::span<const std::uint8_t> data);
  void update(std::string_view data);
  std::array<std::uint8_t, 32> finish();  // the digest; the object is spent afterwards

 private:
  std::unique_ptr<sha256_ctx> ctx_;
};

// The digest in lower-case hex (64 characters).
std::string sha256_hex(std::span<const std::uint8_t> data);
std::string sha256_hex(std::string_view data);

}  // namespace gonio
