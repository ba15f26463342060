// Frame files and the file-system steps that make them durable, internal to gonio::store.
//
// A frame file is a 16-bit grey PNG of the cropped region, with a tEXt chunk (keyword
// "gonio") right after IHDR that carries the format version and what the frame is:
//   gonio frame format_version=1 run=<uuid> target=<i> attempt=<a> exposure=<e>
//   roi=<x>,<y>,<w>,<h> exposure_us=<t>
// Files are written to ".tmp-<name>", fsynced, renamed to <name>; the caller fsyncs the
// folder once after its renames (fsync_dir), which makes the names durable (rename(2) is
// atomic, and only the folder's fsync persists the new entry).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "gonio/common/error.h"
#include "gonio/store/records.h"

namespace gonio::store::files {

inline constexpr std::string_view kTempPrefix = ".tmp-";

// Checks that the frame's pixels match its image_roi and that the crop lies inside it;
// returns the crop to keep (the whole image for an empty crop).
Result<Roi> checked_crop(const FrameInput& frame);

// The PNG bytes of the cropped region, with the tEXt chunk carrying `description`.
Result<std::vector<std::uint8_t>> encode_png16(const FrameInput& frame, const Roi& crop,
                                               std::string_view description);

// Writes `bytes` to dir/.tmp-name, fsyncs it and renames it to dir/name.
Result<void> write_durably(const std::string& dir, const std::string& name,
                           std::span<const std::uint8_t> bytes);
Result<void> fsync_dir(const std::string& dir);
// Creates dir (and missing parents), fsyncing each parent in which it made an entry.
Result<void> make_dirs(const std::string& dir);
Result<std::uint64_t> free_bytes(const std::string& dir);

struct FileDigest {
  std::int64_t bytes = 0;
  std::string sha256;
};
Result<FileDigest> digest_file(const std::string& path);

// Regular files under root, relative to it, sorted.
Result<std::vector<std::string>> list_files(const std::string& root);

}  // namespace gonio::store::files
