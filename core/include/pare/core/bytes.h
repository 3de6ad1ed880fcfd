// Fixed-width fields in byte buffers: file bytes are never aligned, so every
// load goes through memcpy, and every format pare writes itself (the .pdrc
// stream, .glb, the separate steps' chunk and result files) is little-endian.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <type_traits>

namespace pare::bytes {

template <typename T>
inline T byteswap(T v) {
  static_assert(std::is_trivially_copyable_v<T>);
  if constexpr (sizeof(T) == 1) {
    return v;
  } else {
    using U = std::conditional_t<sizeof(T) == 2, std::uint16_t,
                                 std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>;
    U u;
    std::memcpy(&u, &v, sizeof(T));
    if constexpr (sizeof(T) == 2) u = __builtin_bswap16(u);
    if constexpr (sizeof(T) == 4) u = __builtin_bswap32(u);
    if constexpr (sizeof(T) == 8) u = __builtin_bswap64(u);
    std::memcpy(&v, &u, sizeof(T));
    return v;
  }
}

template <typename T>
inline T load(const std::byte* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

template <typename T>
inline T load_endian(const std::byte* p, bool swap) {
  T v = load<T>(p);
  return swap ? byteswap(v) : v;
}

template <typename T>
inline T load_le(const std::byte* p) {
  return load_endian<T>(p, std::endian::native == std::endian::big);
}

template <typename T>
inline void append_le(std::string& s, T v) {
  if constexpr (std::endian::native == std::endian::big) v = byteswap(v);
  char tmp[sizeof(T)];
  std::memcpy(tmp, &v, sizeof(T));
  s.append(tmp, sizeof(T));
}

// A whole array, in one append on a little-endian machine.
template <typename T>
inline void append_le_all(std::string& s, std::span<const T> v) {
  if constexpr (std::endian::native == std::endian::little) {
    s.append(reinterpret_cast<const char*>(v.data()), v.size_bytes());
  } else {
    for (const T& x : v) append_le(s, x);
  }
}

// n values from p into out (which holds n), swapping on a big-endian machine.
template <typename T>
inline void load_le_all(const std::byte* p, std::size_t n, T* out) {
  std::memcpy(out, p, n * sizeof(T));
  if constexpr (std::endian::native == std::endian::big)
    for (std::size_t i = 0; i < n; ++i) out[i] = byteswap(out[i]);
}

}  // namespace pare::bytes
