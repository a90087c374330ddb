#pragma once
/// @file descriptor_distance.h
/// @brief Hamming and squared Euclidean distances between descriptor rows: the hot loops of the
/// vocabulary tree and of k-means (header-only so that they inline into them).

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

/// Compiles a function twice, with and without the POPCNT instruction, and picks one at load
/// time: the baseline x86-64 target has no POPCNT, and the software fallback of
/// __builtin_popcountll costs several times more in the Hamming loops. Every Hamming loop of the
/// package (vocabulary tree, k-means, HBST, the matcher) is compiled this way; the always-inline
/// distances below take the clone's instruction set where they are inlined. The matcher's loops
/// also have an AVX-512 version (ILC_VECTOR_POPCNT_TARGET below).
#if defined(__x86_64__) && defined(__has_attribute)
#if __has_attribute(target_clones)
#define ILC_POPCNT_CLONES __attribute__((target_clones("popcnt", "default")))
#endif
#endif
#ifndef ILC_POPCNT_CLONES
#define ILC_POPCNT_CLONES
#endif

/// Compiles a function for CPUs with AVX-512's vector popcount (VPOPCNTDQ: Ice Lake and later,
/// Zen 4 and later), where the compiler turns a loop of popcounts over arrays of 64-bit words
/// into 8 popcounts per instruction. Only on x86-64 with GCC or Clang; such a function is
/// called only when vectorPopcount() says the CPU has the instructions.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define ILC_VECTOR_POPCNT_TARGET \
  __attribute__((target("popcnt,avx2,avx512f,avx512vl,avx512bw,avx512vpopcntdq")))
#define ILC_HAS_VECTOR_POPCNT_TARGET 1
#else
#define ILC_HAS_VECTOR_POPCNT_TARGET 0
#endif

#if defined(__GNUC__)
#define ILC_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define ILC_ALWAYS_INLINE inline
#endif

namespace ilc {

/// @brief Set bits of @p x: the POPCNT instruction inside an ILC_POPCNT_CLONES function on a CPU
/// that has it.
ILC_ALWAYS_INLINE uint32_t popcount64(uint64_t x) {
  return static_cast<uint32_t>(__builtin_popcountll(x));
}

/// @brief Whether this CPU has POPCNT, i.e. which clone of an ILC_POPCNT_CLONES function runs.
inline bool hardwarePopcount() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  static const bool kHas = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("popcnt") != 0;
  }();
  return kHas;
#else
  return false;
#endif
}

/// @brief Whether this CPU (and its operating system) runs AVX-512 VPOPCNTDQ, i.e. whether an
/// ILC_VECTOR_POPCNT_TARGET function may be called. ILC_VECTOR_POPCNT=0 in the environment says
/// no (to compare, or to rule it out).
inline bool vectorPopcount() {
#if ILC_HAS_VECTOR_POPCNT_TARGET
  static const bool kHas = [] {
    const char* env = std::getenv("ILC_VECTOR_POPCNT");
    if (env != nullptr && std::strcmp(env, "0") == 0) return false;
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") != 0 && __builtin_cpu_supports("avx512vl") != 0 &&
           __builtin_cpu_supports("avx512bw") != 0 &&
           __builtin_cpu_supports("avx512vpopcntdq") != 0 && __builtin_cpu_supports("popcnt") != 0;
  }();
  return kHas;
#else
  return false;
#endif
}

/// @brief Hamming distance in bits between two rows of @p bytes bytes (any alignment).
ILC_ALWAYS_INLINE uint32_t hammingDistance(const uint8_t* a, const uint8_t* b, std::size_t bytes) {
  uint32_t distance = 0;
  std::size_t i = 0;
  for (; i + 8 <= bytes; i += 8) {
    uint64_t x = 0;
    uint64_t y = 0;
    std::memcpy(&x, a + i, 8);
    std::memcpy(&y, b + i, 8);
    distance += popcount64(x ^ y);
  }
  for (; i < bytes; ++i) {
    distance += static_cast<uint32_t>(__builtin_popcount(static_cast<unsigned>(a[i] ^ b[i])));
  }
  return distance;
}

/// @brief Hamming distance in bits for rows of exactly kWords 64-bit words (ORB: 4, BRISK: 8),
/// unrolled by the compiler.
template <std::size_t kWords>
ILC_ALWAYS_INLINE uint32_t hammingDistanceFixed(const uint8_t* a, const uint8_t* b) {
  uint32_t distance = 0;
  for (std::size_t w = 0; w < kWords; ++w) {
    uint64_t x = 0;
    uint64_t y = 0;
    std::memcpy(&x, a + 8 * w, 8);
    std::memcpy(&y, b + 8 * w, 8);
    distance += popcount64(x ^ y);
  }
  return distance;
}

/// @brief Squared Euclidean distance between two rows of @p dims floats.
ILC_ALWAYS_INLINE float squaredL2Distance(const float* a, const float* b, std::size_t dims) {
  // Eight independent sums let the compiler vectorise without reassociating one long sum.
  float s[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  std::size_t i = 0;
  for (; i + 8 <= dims; i += 8) {
    for (std::size_t j = 0; j < 8; ++j) {
      const float d = a[i + j] - b[i + j];
      s[j] += d * d;
    }
  }
  float tail = 0.0F;
  for (; i < dims; ++i) {
    const float d = a[i] - b[i];
    tail += d * d;
  }
  return ((s[0] + s[4]) + (s[1] + s[5])) + ((s[2] + s[6]) + (s[3] + s[7])) + tail;
}

}  // namespace ilc
