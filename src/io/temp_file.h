// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Internal to seistet_io: buffered output under a temporary name, renamed when complete.

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "core/errors.h"

namespace seistet::io {

inline constexpr std::size_t kTempFileBufferBytes = std::size_t{8} << 20;

// Output under a temporary name next to the target, renamed by commit(). Until then the
// destructor removes it, so a failure (or any exception while writing) leaves nothing behind.
class TempFile {
 public:
  TempFile(const std::string& path, std::string format)
      : path_(path),
        temp_path_(path + ".tmp-" + std::to_string(::getpid())),
        format_(std::move(format)) {
    file_ = std::fopen(temp_path_.c_str(), "wb");
    if (file_ == nullptr) fail();
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  ~TempFile() {
    if (committed_) return;
    if (file_ != nullptr) std::fclose(file_);
    std::remove(temp_path_.c_str());
  }

  void write(const void* data, std::size_t bytes) {
    if (used_ + bytes > buffer_.size()) flush();
    if (bytes >= buffer_.size()) {
      write_through(data, bytes);
    } else {
      std::memcpy(buffer_.data() + used_, data, bytes);
      used_ += bytes;
    }
  }
  template <typename T>
  void write_value(T value) {
    write(&value, sizeof value);
  }

  void commit() {
    flush();
    std::FILE* file = file_;
    file_ = nullptr;
    if (std::fclose(file) != 0) fail();
    if (std::rename(temp_path_.c_str(), path_.c_str()) != 0) fail();
    committed_ = true;
  }

 private:
  void flush() {
    write_through(buffer_.data(), used_);
    used_ = 0;
  }
  void write_through(const void* data, std::size_t bytes) {
    if (bytes > 0 && std::fwrite(data, 1, bytes, file_) != bytes) fail();
  }
  [[noreturn]] void fail() const {
    throw InputError("cannot write " + format_ + " file '" + path_ + "': " + std::strerror(errno));
  }

  std::string path_, temp_path_, format_;
  std::FILE* file_ = nullptr;
  std::vector<char> buffer_ = std::vector<char>(kTempFileBufferBytes);
  std::size_t used_ = 0;
  bool committed_ = false;
};

}  // namespace seistet::io
