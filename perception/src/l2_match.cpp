#include "l2_match.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstddef>

#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#include <immintrin.h>
#define AEROASIS_HAVE_X86_DISPATCH 1
#endif

namespace aeroasis::registration_internal {
namespace {

constexpr int kDims = kSiftDimensions;

// Keeps d (of train descriptor j) if it is among the two nearest so far.
inline void Offer(int d, int j, TwoNearest& r) {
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

int Rounded(float squared) { return static_cast<int>(std::lround(std::max(0.0F, squared))); }

void Portable(const float* query, int nq, const float* train, int nt, TwoNearest* out) {
  for (int i = 0; i < nq; ++i) {
    const float* q = query + static_cast<std::ptrdiff_t>(i) * kDims;
    TwoNearest r;
    for (int j = 0; j < nt; ++j) {
      const float* t = train + static_cast<std::ptrdiff_t>(j) * kDims;
      float sum = 0;
      for (int d = 0; d < kDims; ++d) sum += (q[d] - t[d]) * (q[d] - t[d]);
      Offer(Rounded(sum), j, r);
    }
    out[i] = r;
  }
}

#ifdef AEROASIS_HAVE_X86_DISPATCH
// Four queries against sixteen train descriptors per step, as |q|^2 + |t|^2 - 2 q.t: the train set
// dimension-major in blocks of eight (element d of descriptor j at (j / 8 * kDims + d) * 8 + j % 8,
// the padding zero), so one load holds a dimension of a block and each query element is broadcast
// against two blocks. Candidates are offered in train order, as the portable loop does.
__attribute__((target("avx2,fma"))) void Avx2(const float* query, int nq, const float* train,
                                              int nt, TwoNearest* out) {
  const int blocks = (nt + 15) / 16 * 2;
  std::vector<float> t(static_cast<std::size_t>(blocks) * kDims * 8, 0.0F);
  std::vector<float> t_norm(static_cast<std::size_t>(blocks) * 8, 0.0F);
  for (int j = 0; j < nt; ++j) {
    const float* row = train + static_cast<std::ptrdiff_t>(j) * kDims;
    float* block = t.data() + static_cast<std::ptrdiff_t>(j / 8) * kDims * 8 + j % 8;
    float norm = 0;
    for (int d = 0; d < kDims; ++d) {
      block[d * 8] = row[d];
      norm += row[d] * row[d];
    }
    t_norm[static_cast<std::size_t>(j)] = norm;
  }
  const std::vector<float> zero(kDims, 0.0F);
  alignas(32) float lanes[16];
  for (int i = 0; i < nq; i += 4) {
    const float* q[4];
    float q_norm[4];
    TwoNearest r[4];
    const int rows = std::min(4, nq - i);
    for (int k = 0; k < 4; ++k) {
      q[k] = k < rows ? query + static_cast<std::ptrdiff_t>(i + k) * kDims : zero.data();
      q_norm[k] = 0;
      for (int d = 0; d < kDims; ++d) q_norm[k] += q[k][d] * q[k][d];
    }
    for (int b = 0; b < blocks; b += 2) {
      const float* t0 = t.data() + static_cast<std::ptrdiff_t>(b) * kDims * 8;
      const float* t1 = t0 + kDims * 8;
      // Eight accumulators, named: an array of them would live in memory.
      __m256 a00 = _mm256_setzero_ps(), a01 = a00, a10 = a00, a11 = a00;
      __m256 a20 = a00, a21 = a00, a30 = a00, a31 = a00;
      const float* q0 = q[0];
      const float* q1 = q[1];
      const float* q2 = q[2];
      const float* q3 = q[3];
      for (int d = 0; d < kDims; ++d) {
        const __m256 v0 = _mm256_loadu_ps(t0 + d * 8);
        const __m256 v1 = _mm256_loadu_ps(t1 + d * 8);
        const __m256 b0 = _mm256_broadcast_ss(q0 + d);
        const __m256 b1 = _mm256_broadcast_ss(q1 + d);
        const __m256 b2 = _mm256_broadcast_ss(q2 + d);
        const __m256 b3 = _mm256_broadcast_ss(q3 + d);
        a00 = _mm256_fmadd_ps(b0, v0, a00);
        a01 = _mm256_fmadd_ps(b0, v1, a01);
        a10 = _mm256_fmadd_ps(b1, v0, a10);
        a11 = _mm256_fmadd_ps(b1, v1, a11);
        a20 = _mm256_fmadd_ps(b2, v0, a20);
        a21 = _mm256_fmadd_ps(b2, v1, a21);
        a30 = _mm256_fmadd_ps(b3, v0, a30);
        a31 = _mm256_fmadd_ps(b3, v1, a31);
      }
      const __m256 acc[4][2] = {{a00, a01}, {a10, a11}, {a20, a21}, {a30, a31}};
      const __m256 tn0 = _mm256_loadu_ps(t_norm.data() + static_cast<std::ptrdiff_t>(b) * 8);
      const __m256 tn1 = _mm256_loadu_ps(t_norm.data() + static_cast<std::ptrdiff_t>(b) * 8 + 8);
      const __m256 minus_two = _mm256_set1_ps(-2.0F);
      const int j0 = b * 8;
      const int valid = std::min(16, nt - j0);
      for (int k = 0; k < rows; ++k) {
        const __m256 qn = _mm256_set1_ps(q_norm[k]);
        const __m256 d0 = _mm256_fmadd_ps(minus_two, acc[k][0], _mm256_add_ps(qn, tn0));
        const __m256 d1 = _mm256_fmadd_ps(minus_two, acc[k][1], _mm256_add_ps(qn, tn1));
        // A block none of whose distances beats the second best is skipped whole.
        const __m256 second = _mm256_set1_ps(static_cast<float>(r[k].second_distance));
        const int closer = _mm256_movemask_ps(_mm256_cmp_ps(d0, second, _CMP_LT_OQ)) |
                           (_mm256_movemask_ps(_mm256_cmp_ps(d1, second, _CMP_LT_OQ)) << 8);
        if ((closer & ((1 << valid) - 1)) == 0) continue;
        _mm256_store_ps(lanes, d0);
        _mm256_store_ps(lanes + 8, d1);
        for (int l = 0; l < valid; ++l) Offer(Rounded(lanes[l]), j0 + l, r[k]);
      }
    }
    for (int k = 0; k < rows; ++k) out[i + k] = r[k];
  }
}
#endif

}  // namespace

std::vector<L2Kernel> AvailableL2Kernels() {
  std::vector<L2Kernel> kernels;
#ifdef AEROASIS_HAVE_X86_DISPATCH
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
    kernels.push_back(L2Kernel::kAvx2);
  }
#endif
  kernels.push_back(L2Kernel::kPortable);
  return kernels;
}

void L2TwoNearest(const float* query, int nq, const float* train, int nt, TwoNearest* out,
                  L2Kernel kernel) {
  switch (kernel) {
#ifdef AEROASIS_HAVE_X86_DISPATCH
    case L2Kernel::kAvx2:
      Avx2(query, nq, train, nt, out);
      return;
#else
    case L2Kernel::kAvx2:
      assert(false && "kernel not available on this CPU (AvailableL2Kernels)");
      break;
#endif
    case L2Kernel::kPortable:
      break;
  }
  Portable(query, nq, train, nt, out);
}

}  // namespace aeroasis::registration_internal
