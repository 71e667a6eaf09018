#pragma once
/// @file
/// The fixed-size text fields of the topic types (names, event texts):
/// NUL-padded octet arrays, read and written without overrunning them.
#include <time.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <string>

namespace skinwbc::runtime {

/// The text up to the first NUL (or the whole field).
template <std::size_t N>
std::string text_of(const std::array<std::uint8_t, N>& field) {
  const auto* p = reinterpret_cast<const char*>(field.data());
  return std::string(p, strnlen(p, N));
}

/// `text` into `field`, cut to N - 1 bytes, NUL-padded.
template <std::size_t N>
void set_text(std::array<std::uint8_t, N>& field, const std::string& text) {
  field.fill(0);
  std::memcpy(field.data(), text.data(), std::min(text.size(), N - 1));
}

/// Whether `field` holds exactly `name` (no allocation).
template <std::size_t N>
bool text_equals(const std::array<std::uint8_t, N>& field, const std::string& name) {
  const auto* p = reinterpret_cast<const char*>(field.data());
  const std::size_t len = strnlen(p, N);
  return len == name.size() && std::memcmp(p, name.data(), len) == 0;
}

/// CLOCK_REALTIME in ns: the stamp of events and commands, which other
/// processes and machines compare.
inline std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace skinwbc::runtime
