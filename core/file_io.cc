#include "core/file_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <string>
#include <system_error>
#include <utility>

namespace mg::core {

Result<std::string> ReadFileToString(const std::filesystem::path& path, size_t max_bytes) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return MakeError(ErrorCode::kNotFound, path.string() + ": no such file");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return MakeError(ErrorCode::kIo, path.string() + ": " + ec.message());
  if (size > max_bytes)
    return MakeError(ErrorCode::kInvalidArgument, path.string() + ": file too large: expected at most " +
                                                      std::to_string(max_bytes) + " bytes, got " + std::to_string(size));
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(ErrorCode::kIo, path.string() + ": cannot open: " + std::strerror(errno));
  std::string data(static_cast<size_t>(size), '\0');
  in.read(data.data(), static_cast<std::streamsize>(size));
  if (static_cast<size_t>(in.gcount()) != size) return MakeError(ErrorCode::kIo, path.string() + ": short read");
  return data;
}

Result<AtomicFile> AtomicFile::Create(const std::filesystem::path& path) {
  static std::atomic<unsigned> counter{0};
  std::filesystem::path tmp = path.string() + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return MakeError(ErrorCode::kIo, tmp.string() + ": cannot create: " + std::strerror(errno));
  return AtomicFile(path, std::move(tmp), fd);
}

AtomicFile::AtomicFile(std::filesystem::path path, std::filesystem::path tmp, int fd)
    : path_(std::move(path)), tmp_(std::move(tmp)), fd_(fd) {}

AtomicFile::AtomicFile(AtomicFile&& other) noexcept
    : path_(std::move(other.path_)), tmp_(std::move(other.tmp_)), fd_(std::exchange(other.fd_, -1)) {}

AtomicFile::~AtomicFile() { Drop(); }

void AtomicFile::Drop() {
  if (fd_ < 0) return;
  ::close(fd_);
  ::unlink(tmp_.c_str());
  fd_ = -1;
}

Status AtomicFile::WriteAt(size_t offset, std::string_view data) {
  if (fd_ < 0) return MakeError(ErrorCode::kFailedPrecondition, tmp_.string() + ": write after the file was closed");
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::pwrite(fd_, data.data() + done, data.size() - done, static_cast<off_t>(offset + done));
    if (n < 0) {
      if (errno == EINTR) continue;
      return MakeError(ErrorCode::kIo, tmp_.string() + ": write failed: " + std::strerror(errno));
    }
    done += static_cast<size_t>(n);
  }
  return Status::Ok();
}

void AtomicFile::StartWriteback() {
#if defined(__linux__)
  if (fd_ >= 0) ::sync_file_range(fd_, 0, 0, SYNC_FILE_RANGE_WRITE);
#endif
}

Status AtomicFile::Commit() {
  if (fd_ < 0) return MakeError(ErrorCode::kFailedPrecondition, tmp_.string() + ": committed twice or closed");
  const int fd = std::exchange(fd_, -1);
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    ::unlink(tmp_.c_str());
    return MakeError(ErrorCode::kIo, tmp_.string() + ": fsync/close failed: " + std::strerror(errno));
  }
  if (::rename(tmp_.c_str(), path_.c_str()) != 0) {
    const std::string msg = std::strerror(errno);
    ::unlink(tmp_.c_str());
    return MakeError(ErrorCode::kIo, path_.string() + ": rename failed: " + msg);
  }
  // Make the rename itself durable.
  const int dfd = ::open(path_.parent_path().empty() ? "." : path_.parent_path().c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return Status::Ok();
}

Status WriteFileAtomic(const std::filesystem::path& path, std::string_view data) {
  auto file = AtomicFile::Create(path);
  if (!file.ok()) return file.error();
  MG_RETURN_IF_ERROR(file->WriteAt(0, data));
  return file->Commit();
}

}  // namespace mg::core
