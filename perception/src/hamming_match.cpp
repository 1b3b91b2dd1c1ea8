#include "hamming_match.hpp"

#include <cassert>
#include <cstddef>

#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#include <immintrin.h>
#define AEROASIS_HAVE_X86_DISPATCH 1
#endif

namespace aeroasis::registration_internal {
namespace {

// Keeps d (of train descriptor j) if it is among the two nearest so far.
[[gnu::always_inline]] inline void Offer(int d, int j, TwoNearest& r) {
  if (d < r.second_distance) {
    if (d < r.best_distance) {
      r.second_distance = r.best_distance;
      r.best_distance = d;
      r.best = j;
    } else {
      r.second_distance = d;
    }
  }
}

// The scalar loop, inlined into a POPCNT and a portable entry point.
[[gnu::always_inline]] inline void ScalarLoop(const std::uint64_t* query, int nq,
                                              const std::uint64_t* train, int nt, TwoNearest* out) {
  for (int i = 0; i < nq; ++i) {
    const std::uint64_t* q = query + 4 * static_cast<std::ptrdiff_t>(i);
    TwoNearest r;
    for (int j = 0; j < nt; ++j) {
      const std::uint64_t* t = train + 4 * static_cast<std::ptrdiff_t>(j);
      Offer(__builtin_popcountll(q[0] ^ t[0]) + __builtin_popcountll(q[1] ^ t[1]) +
                __builtin_popcountll(q[2] ^ t[2]) + __builtin_popcountll(q[3] ^ t[3]),
            j, r);
    }
    out[i] = r;
  }
}

void Portable(const std::uint64_t* query, int nq, const std::uint64_t* train, int nt,
              TwoNearest* out) {
  ScalarLoop(query, nq, train, nt, out);
}

#ifdef AEROASIS_HAVE_X86_DISPATCH
// The train set word-major for the vector kernels: word w of descriptor j at w * stride + j
// (stride: nt rounded up to whole blocks, the padding zero), so one load holds a word of a block.
std::vector<std::uint64_t> WordMajor(const std::uint64_t* train, int nt, int stride) {
  std::vector<std::uint64_t> words(4 * static_cast<std::size_t>(stride), 0);
  for (int j = 0; j < nt; ++j) {
    for (int w = 0; w < 4; ++w) {
      words[static_cast<std::size_t>(w * stride + j)] =
          train[4 * static_cast<std::ptrdiff_t>(j) + w];
    }
  }
  return words;
}

// Offers the lanes of a block (train descriptors j, j + 1, ...) that `closer` marks, in order.
void OfferBlock(const long long* lanes, unsigned closer, int j, int valid, TwoNearest& r) {
  for (int k = 0; k < valid; ++k) {
    if ((closer >> k) & 1U) Offer(static_cast<int>(lanes[k]), j + k, r);
  }
}

__attribute__((target("popcnt"))) void Popcnt(const std::uint64_t* query, int nq,
                                              const std::uint64_t* train, int nt, TwoNearest* out) {
  ScalarLoop(query, nq, train, nt, out);
}

// Eight train descriptors at a time: the train set word-major (word w of descriptor j at
// w * stride + j), so that one load holds word w of eight descriptors. A block whose eight
// distances are all at or beyond the current second best is skipped whole; the others are offered
// one by one in train order, exactly as the scalar loop does (the second best only falls within a
// block, so a lane the mask leaves out would have been refused anyway).
__attribute__((target("avx512f,avx512vpopcntdq"))) void Avx512(const std::uint64_t* query, int nq,
                                                               const std::uint64_t* train, int nt,
                                                               TwoNearest* out) {
  const int stride = (nt + 7) / 8 * 8;
  const std::vector<std::uint64_t> words = WordMajor(train, nt, stride);
  const std::uint64_t* t0 = words.data();
  const std::uint64_t* t1 = t0 + stride;
  const std::uint64_t* t2 = t1 + stride;
  const std::uint64_t* t3 = t2 + stride;
  alignas(64) long long lanes[8];
  for (int i = 0; i < nq; ++i) {
    const std::uint64_t* q = query + 4 * static_cast<std::ptrdiff_t>(i);
    const __m512i q0 = _mm512_set1_epi64(static_cast<long long>(q[0]));
    const __m512i q1 = _mm512_set1_epi64(static_cast<long long>(q[1]));
    const __m512i q2 = _mm512_set1_epi64(static_cast<long long>(q[2]));
    const __m512i q3 = _mm512_set1_epi64(static_cast<long long>(q[3]));
    TwoNearest r;
    for (int j = 0; j < nt; j += 8) {
      __m512i d = _mm512_popcnt_epi64(_mm512_xor_si512(q0, _mm512_loadu_si512(t0 + j)));
      d = _mm512_add_epi64(d,
                           _mm512_popcnt_epi64(_mm512_xor_si512(q1, _mm512_loadu_si512(t1 + j))));
      d = _mm512_add_epi64(d,
                           _mm512_popcnt_epi64(_mm512_xor_si512(q2, _mm512_loadu_si512(t2 + j))));
      d = _mm512_add_epi64(d,
                           _mm512_popcnt_epi64(_mm512_xor_si512(q3, _mm512_loadu_si512(t3 + j))));
      const int valid = nt - j < 8 ? nt - j : 8;
      const __mmask8 in_range = static_cast<__mmask8>((1U << valid) - 1U);
      const __mmask8 closer =
          _mm512_mask_cmplt_epi64_mask(in_range, d, _mm512_set1_epi64(r.second_distance));
      if (closer == 0) continue;
      _mm512_store_si512(lanes, d);
      OfferBlock(lanes, closer, j, valid, r);
    }
    out[i] = r;
  }
}

// The set bits of each byte of v (a nibble lookup).
__attribute__((target("avx2"), always_inline)) inline __m256i ByteCounts(__m256i lut,
                                                                         __m256i nibble,
                                                                         __m256i v) {
  const __m256i lo = _mm256_shuffle_epi8(lut, _mm256_and_si256(v, nibble));
  const __m256i hi = _mm256_shuffle_epi8(lut, _mm256_and_si256(_mm256_srli_epi16(v, 4), nibble));
  return _mm256_add_epi8(lo, hi);
}

// Four train descriptors at a time with AVX2, which has no popcount of its own: per byte from a
// nibble lookup (vpshufb), the four words' byte counts added (at most 32, no overflow), then
// summed per 64-bit lane (vpsadbw). The same word-major layout and block skipping as Avx512.
__attribute__((target("avx2"))) void Avx2(const std::uint64_t* query, int nq,
                                          const std::uint64_t* train, int nt, TwoNearest* out) {
  const int stride = (nt + 3) / 4 * 4;
  const std::vector<std::uint64_t> words = WordMajor(train, nt, stride);
  const __m256i lut = _mm256_setr_epi8(0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4, 0, 1, 1, 2,
                                       1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4);
  const __m256i nibble = _mm256_set1_epi8(0x0f);
  const auto* t = reinterpret_cast<const __m256i*>(words.data());
  const int blocks = stride / 4;
  alignas(32) long long lanes[4];
  for (int i = 0; i < nq; ++i) {
    const std::uint64_t* q = query + 4 * static_cast<std::ptrdiff_t>(i);
    const __m256i q0 = _mm256_set1_epi64x(static_cast<long long>(q[0]));
    const __m256i q1 = _mm256_set1_epi64x(static_cast<long long>(q[1]));
    const __m256i q2 = _mm256_set1_epi64x(static_cast<long long>(q[2]));
    const __m256i q3 = _mm256_set1_epi64x(static_cast<long long>(q[3]));
    TwoNearest r;
    for (int b = 0; b < blocks; ++b) {
      __m256i c = ByteCounts(lut, nibble, _mm256_xor_si256(q0, _mm256_loadu_si256(t + b)));
      c = _mm256_add_epi8(
          c, ByteCounts(lut, nibble, _mm256_xor_si256(q1, _mm256_loadu_si256(t + blocks + b))));
      c = _mm256_add_epi8(
          c, ByteCounts(lut, nibble, _mm256_xor_si256(q2, _mm256_loadu_si256(t + 2 * blocks + b))));
      c = _mm256_add_epi8(
          c, ByteCounts(lut, nibble, _mm256_xor_si256(q3, _mm256_loadu_si256(t + 3 * blocks + b))));
      const __m256i d = _mm256_sad_epu8(c, _mm256_setzero_si256());
      const int closer = _mm256_movemask_pd(
          _mm256_castsi256_pd(_mm256_cmpgt_epi64(_mm256_set1_epi64x(r.second_distance), d)));
      if (closer == 0) continue;
      _mm256_store_si256(reinterpret_cast<__m256i*>(lanes), d);
      const int j = 4 * b;
      const int valid = nt - j < 4 ? nt - j : 4;
      OfferBlock(lanes, static_cast<unsigned>(closer), j, valid, r);
    }
    out[i] = r;
  }
}
#endif

[[gnu::always_inline]] inline int Distance(const std::uint64_t* a, const std::uint64_t* b) {
  return __builtin_popcountll(a[0] ^ b[0]) + __builtin_popcountll(a[1] ^ b[1]) +
         __builtin_popcountll(a[2] ^ b[2]) + __builtin_popcountll(a[3] ^ b[3]);
}

int PortableDistance(const std::uint64_t* a, const std::uint64_t* b) { return Distance(a, b); }

#ifdef AEROASIS_HAVE_X86_DISPATCH
__attribute__((target("popcnt"))) int PopcntDistance(const std::uint64_t* a,
                                                     const std::uint64_t* b) {
  return Distance(a, b);
}
#endif

}  // namespace

int HammingDistance(const std::uint64_t* a, const std::uint64_t* b) {
#ifdef AEROASIS_HAVE_X86_DISPATCH
  static const auto distance = __builtin_cpu_supports("popcnt") ? PopcntDistance : PortableDistance;
  return distance(a, b);
#else
  return PortableDistance(a, b);
#endif
}

std::vector<HammingKernel> AvailableHammingKernels() {
  std::vector<HammingKernel> kernels;
#ifdef AEROASIS_HAVE_X86_DISPATCH
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vpopcntdq")) {
    kernels.push_back(HammingKernel::kAvx512);
  }
  if (__builtin_cpu_supports("avx2")) kernels.push_back(HammingKernel::kAvx2);
  if (__builtin_cpu_supports("popcnt")) kernels.push_back(HammingKernel::kPopcnt);
#endif
  kernels.push_back(HammingKernel::kPortable);
  return kernels;
}

void HammingTwoNearest(const std::uint64_t* query, int nq, const std::uint64_t* train, int nt,
                       TwoNearest* out, HammingKernel kernel) {
  switch (kernel) {
#ifdef AEROASIS_HAVE_X86_DISPATCH
    case HammingKernel::kAvx512:
      Avx512(query, nq, train, nt, out);
      return;
    case HammingKernel::kAvx2:
      Avx2(query, nq, train, nt, out);
      return;
    case HammingKernel::kPopcnt:
      Popcnt(query, nq, train, nt, out);
      return;
#else
    case HammingKernel::kAvx2:
    case HammingKernel::kAvx512:
    case HammingKernel::kPopcnt:
      assert(false && "kernel not available on this CPU (AvailableHammingKernels)");
      break;
#endif
    case HammingKernel::kPortable:
      break;
  }
  Portable(query, nq, train, nt, out);
}

}  // namespace aeroasis::registration_internal
