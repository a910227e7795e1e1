// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Flat byte buffers for shipping plain data between ranks: values and vectors of trivially
// copyable types, read back in the order they were written.

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace seistet {

class ByteWriter {
 public:
  /// Room for `n` more bytes: one allocation for a buffer whose size is known in advance.
  void reserve(std::size_t n) { bytes_.reserve(bytes_.size() + n); }

  template <typename T>
  void put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const std::uint8_t*>(&value);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  template <typename T>
  void put_vector(const std::vector<T>& values) {
    static_assert(std::is_trivially_copyable_v<T>);
    put<std::uint64_t>(values.size());
    // An empty vector's data() may be null; pointer arithmetic on it is best left undone.
    if (values.empty()) return;
    const auto* p = reinterpret_cast<const std::uint8_t*>(values.data());
    bytes_.insert(bytes_.end(), p, p + values.size() * sizeof(T));
  }
  void put_string(const std::string& s) { put_vector(std::vector<char>(s.begin(), s.end())); }
  std::vector<std::uint8_t> take() { return std::move(bytes_); }

 private:
  std::vector<std::uint8_t> bytes_;
};

/// Throws std::runtime_error when reading past the end (a truncated or foreign buffer).
class ByteReader {
 public:
  ByteReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  explicit ByteReader(const std::vector<std::uint8_t>& bytes)
      : ByteReader(bytes.data(), bytes.size()) {}
  explicit ByteReader(std::vector<std::uint8_t>&&) = delete;  // would read a destroyed buffer

  template <typename T>
  T get() {
    static_assert(std::is_trivially_copyable_v<T>);
    T value;
    std::memcpy(&value, take(sizeof(T)), sizeof(T));
    return value;
  }
  template <typename T>
  std::vector<T> get_vector() {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto n = get<std::uint64_t>();
    if (n > (size_ - offset_) / sizeof(T)) throw std::runtime_error("byte buffer truncated");
    std::vector<T> values(n);
    // memcpy with a null pointer is undefined even for zero bytes, and an empty vector's
    // data() (or an empty buffer's) may be null.
    if (n > 0) std::memcpy(values.data(), take(n * sizeof(T)), n * sizeof(T));
    return values;
  }
  std::string get_string() {
    const auto chars = get_vector<char>();
    return std::string(chars.begin(), chars.end());
  }
  bool at_end() const { return offset_ == size_; }
  std::size_t remaining() const { return size_ - offset_; }

 private:
  const std::uint8_t* take(std::size_t n) {
    if (n > size_ - offset_) throw std::runtime_error("byte buffer truncated");
    const std::uint8_t* p = data_ + offset_;
    offset_ += n;
    return p;
  }
  const std::uint8_t* data_;
  std::size_t size_, offset_ = 0;
};

}  // namespace seistet
