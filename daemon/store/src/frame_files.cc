#include "frame_files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "gonio/common/png.h"
#include "gonio/common/sha256.h"

namespace gonio::store::files {
namespace {

namespace fs = std::filesystem;

tl::unexpected<Error> errno_error(std::string_view what, const std::string& path) {
  return make_error(ErrorCode::kIo, "{}: {}: {}", path, what, std::strerror(errno));
}

// A file descriptor closed on scope exit.
class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }
  int release() { return std::exchange(fd_, -1); }

 private:
  int fd_;
};

}  // namespace

Result<Roi> checked_crop(const FrameInput& frame) {
  const Roi& im = frame.image_roi;
  if (im.width <= 0 || im.height <= 0)
    return make_error(ErrorCode::kInvalidArgument, "exposure {}: image is {}x{}: must not be empty",
                      frame.exposure_index, im.width, im.height);
  const std::size_t n = static_cast<std::size_t>(im.width) * static_cast<std::size_t>(im.height);
  if (frame.pixels.size() != n)
    return make_error(ErrorCode::kInvalidArgument,
                      "exposure {}: {} pixels for a {}x{} image (expected {})",
                      frame.exposure_index, frame.pixels.size(), im.width, im.height, n);
  Roi c = frame.crop;
  if (c.width == 0 && c.height == 0) return im;
  if (c.width <= 0 || c.height <= 0 || c.x < im.x || c.y < im.y ||
      c.x + c.width > im.x + im.width || c.y + c.height > im.y + im.height)
    return make_error(
        ErrorCode::kInvalidArgument,
        "exposure {}: crop {}x{} at ({}, {}) is not inside the image {}x{} at ({}, {})",
        frame.exposure_index, c.width, c.height, c.x, c.y, im.width, im.height, im.x, im.y);
  return c;
}

Result<std::vector<std::uint8_t>> encode_png16(const FrameInput& frame, const Roi& crop,
                                               std::string_view description) {
  const Roi& im = frame.image_roi;
  const std::uint16_t* base =
      frame.pixels.data() +
      static_cast<std::size_t>(crop.y - im.y) * static_cast<std::size_t>(im.width) +
      static_cast<std::size_t>(crop.x - im.x);
  PngImage png;
  png.width = crop.width;
  png.height = crop.height;
  png.bit_depth = 16;
  png.row = [&](int y) {
    return static_cast<const void*>(base + static_cast<std::size_t>(y) *
                                               static_cast<std::size_t>(im.width));
  };
  // Level 1: noisy 16-bit data barely compresses further, and the commit waits for it. The
  // description goes into a tEXt chunk keyed "gonio" (PNG spec §11.3.4.3).
  auto bytes = encode_png(png, PngOptions{1, "gonio", std::string(description)});
  if (!bytes)
    return make_error(ErrorCode::kInternal, "exposure {}: PNG encoding of {}x{} failed: {}",
                      frame.exposure_index, crop.width, crop.height, bytes.error().message);
  return std::move(*bytes);
}

Result<void> write_durably(const std::string& dir, const std::string& name,
                           std::span<const std::uint8_t> bytes) {
  const std::string temp = dir + "/" + std::string(kTempPrefix) + name;
  const std::string final_path = dir + "/" + name;
  Fd fd(::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
  if (fd.get() < 0) return errno_error("cannot create", temp);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd.get(), bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      auto e = errno_error("cannot write", temp);
      ::unlink(temp.c_str());
      return e;
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd.get()) != 0) {
    auto e = errno_error("fsync failed", temp);
    ::unlink(temp.c_str());
    return e;
  }
  if (::close(fd.release()) != 0) {
    auto e = errno_error("close failed", temp);
    ::unlink(temp.c_str());
    return e;
  }
  if (::rename(temp.c_str(), final_path.c_str()) != 0) {
    auto e = errno_error("cannot rename to " + final_path, temp);
    ::unlink(temp.c_str());
    return e;
  }
  return {};
}

Result<void> fsync_dir(const std::string& dir) {
  Fd fd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (fd.get() < 0) return errno_error("cannot open folder", dir);
  if (::fsync(fd.get()) != 0) return errno_error("fsync of the folder failed", dir);
  return {};
}

Result<void> make_dirs(const std::string& dir) {
  struct stat st {};
  if (::stat(dir.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) return {};
    return make_error(ErrorCode::kIo, "{}: exists and is not a folder", dir);
  }
  const fs::path p(dir);
  const std::string parent = p.parent_path().empty() ? "." : p.parent_path().string();
  if (parent != dir) GONIO_TRY(make_dirs(parent));
  if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) return errno_error("cannot create", dir);
  return fsync_dir(parent);
}

Result<std::uint64_t> free_bytes(const std::string& dir) {
  struct statvfs s {};
  if (::statvfs(dir.c_str(), &s) != 0) return errno_error("statvfs failed", dir);
  return static_cast<std::uint64_t>(s.f_bavail) * static_cast<std::uint64_t>(s.f_frsize);
}

Result<FileDigest> digest_file(const std::string& path) {
  Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) return errno_error("cannot open", path);
  Sha256 sha;
  FileDigest d;
  std::vector<std::uint8_t> buf(1 << 16);
  for (;;) {
    const ssize_t n = ::read(fd.get(), buf.data(), buf.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno_error("cannot read", path);
    }
    if (n == 0) break;
    sha.update(std::span(buf.data(), static_cast<std::size_t>(n)));
    d.bytes += n;
  }
  std::string hex;
  for (const std::uint8_t b : sha.finish())
    hex += fmt::format("{:02x}", b);
  d.sha256 = std::move(hex);
  return d;
}

Result<std::vector<std::string>> list_files(const std::string& root) {
  std::vector<std::string> out;
  std::error_code ec;
  if (!fs::exists(root, ec)) return out;
  for (auto it = fs::recursive_directory_iterator(root, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    if (it->is_regular_file(ec)) out.push_back(fs::relative(it->path(), root, ec).string());
  }
  if (ec) return make_error(ErrorCode::kIo, "{}: cannot list: {}", root, ec.message());
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace gonio::store::files
