// The lane kernel of render_lanes.hpp, compiled once per instruction set: render_lanes.cpp includes
// this file inside a target region with AEROASIS_LANES (4 or 8) defined. Every line does, per lane,
// the scalar renderer's operations in the scalar order (camera.cpp: the gap, cast and shade_pixel
// lambdas of RenderFrame; render_lanes.cpp: DrawNormalPairsScalar and Level); selects stand in for
// its branches.

constexpr int kLanes = AEROASIS_LANES;
typedef double VD __attribute__((vector_size(8 * kLanes)));
typedef std::int64_t VM __attribute__((vector_size(8 * kLanes)));  // masks of VD: 0 or -1
typedef float VF __attribute__((vector_size(4 * kLanes)));
typedef std::int32_t VI __attribute__((vector_size(4 * kLanes)));

[[gnu::always_inline]] inline VD Splat(double x) {
  VD v;
  for (int l = 0; l < kLanes; ++l) v[l] = x;
  return v;
}

[[gnu::always_inline]] inline VI SplatInt(int x) {
  VI v;
  for (int l = 0; l < kLanes; ++l) v[l] = x;
  return v;
}

[[gnu::always_inline]] inline bool Any(VM m) {
#if AEROASIS_LANES == 4
  return _mm256_movemask_pd(reinterpret_cast<__m256d>(m)) != 0;
#else
  return _mm512_test_epi64_mask(reinterpret_cast<__m512i>(m), reinterpret_cast<__m512i>(m)) != 0;
#endif
}

[[gnu::always_inline]] inline VD Sqrt(VD x) {
#if AEROASIS_LANES == 4
  return reinterpret_cast<VD>(_mm256_sqrt_pd(reinterpret_cast<__m256d>(x)));
#else
  // The masked form: the plain one's undefined pass-through trips GCC 12's -Wmaybe-uninitialized.
  const __m512d v = reinterpret_cast<__m512d>(x);
  return reinterpret_cast<VD>(_mm512_mask_sqrt_pd(v, 0xFF, v));
#endif
}

// std::abs: the sign bit cleared.
[[gnu::always_inline]] inline VD Abs(VD x) {
  return reinterpret_cast<VD>(reinterpret_cast<VM>(x) & std::numeric_limits<std::int64_t>::max());
}

// std::clamp(x, lo, hi), including which operand it returns (so signed zeros come out the same).
[[gnu::always_inline]] inline VD Clamp(VD x, double lo, double hi) {
  const VD vlo = Splat(lo), vhi = Splat(hi);
  return x < vlo ? vlo : (vhi < x ? vhi : x);
}

// SurfaceCells::TapsOf: the four cells around a point in base-cell units (as float offsets into
// the cells) and the bilinear weights.
struct LaneTaps {
  VI p00, p10, p01, p11;
  VF fc, fr;
};

[[gnu::always_inline]] inline LaneTaps TapsOf(const LaneFrame& f, VD x, VD y) {
  const VD xc = Clamp(x - 0.5, f.lo_col, f.hi_col);
  const VD yc = Clamp(y - 0.5, f.lo_row, f.hi_row);
  const VI c0 = __builtin_convertvector(xc, VI);
  const VI r0 = __builtin_convertvector(yc, VI);
  const VI hi_col = SplatInt(f.hi_col), hi_row = SplatInt(f.hi_row);
  // std::min(c0 + 1, hi): hi only where it is less.
  const VI c1 = hi_col < c0 + 1 ? hi_col : c0 + 1;
  const VI r1 = hi_row < r0 + 1 ? hi_row : r0 + 1;
  LaneTaps t;
  const VI col0 = c0 * f.cell_stride, col1 = c1 * f.cell_stride;
  const VI row0 = r0 * f.row_stride, row1 = r1 * f.row_stride;
  t.p00 = row0 + col0;
  t.p10 = row0 + col1;
  t.p01 = row1 + col0;
  t.p11 = row1 + col1;
  t.fc = __builtin_convertvector(xc - __builtin_convertvector(c0, VD), VF);
  t.fr = __builtin_convertvector(yc - __builtin_convertvector(r0, VD), VF);
  return t;
}

[[gnu::always_inline]] inline VF Gather(const float* cells, VI offset, int channel) {
  VF v;
  for (int l = 0; l < kLanes; ++l) v[l] = cells[offset[l] + channel];
  return v;
}

// Blend's arithmetic on the four corners' values.
[[gnu::always_inline]] inline VF Bilinear(const LaneTaps& t, VF p00, VF p10, VF p01, VF p11) {
  const VF top = p00 + t.fc * (p10 - p00);
  const VF bottom = p01 + t.fc * (p11 - p01);
  return top + t.fr * (bottom - top);
}

// One channel of the cells, bilinearly, in float as the scalar samplers blend it.
[[gnu::always_inline]] inline VF Blend(const LaneFrame& f, const LaneTaps& t, int channel) {
  return Bilinear(t, Gather(f.cells, t.p00, channel), Gather(f.cells, t.p10, channel),
                  Gather(f.cells, t.p01, channel), Gather(f.cells, t.p11, channel));
}

// The eight floats from each lane's offset on (plus skip), transposed: out[k][l] is
// cells[offset[l] + skip + k]. Two loads a lane and a transpose instead of a load per lane and
// float.
#if AEROASIS_LANES == 8
[[gnu::always_inline]] inline void LoadTransposed(const float* cells, VI offset, int skip,
                                                  VF* out) {
  __m256 r[8];
  for (int l = 0; l < 8; ++l) r[l] = _mm256_loadu_ps(cells + offset[l] + skip);
  const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]);
  const __m256 t1 = _mm256_unpackhi_ps(r[0], r[1]);
  const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]);
  const __m256 t3 = _mm256_unpackhi_ps(r[2], r[3]);
  const __m256 t4 = _mm256_unpacklo_ps(r[4], r[5]);
  const __m256 t5 = _mm256_unpackhi_ps(r[4], r[5]);
  const __m256 t6 = _mm256_unpacklo_ps(r[6], r[7]);
  const __m256 t7 = _mm256_unpackhi_ps(r[6], r[7]);
  const __m256 s0 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 s1 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 s2 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 s3 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 s4 = _mm256_shuffle_ps(t4, t6, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 s5 = _mm256_shuffle_ps(t4, t6, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 s6 = _mm256_shuffle_ps(t5, t7, _MM_SHUFFLE(1, 0, 1, 0));
  const __m256 s7 = _mm256_shuffle_ps(t5, t7, _MM_SHUFFLE(3, 2, 3, 2));
  out[0] = reinterpret_cast<VF>(_mm256_permute2f128_ps(s0, s4, 0x20));
  out[1] = reinterpret_cast<VF>(_mm256_permute2f128_ps(s1, s5, 0x20));
  out[2] = reinterpret_cast<VF>(_mm256_permute2f128_ps(s2, s6, 0x20));
  out[3] = reinterpret_cast<VF>(_mm256_permute2f128_ps(s3, s7, 0x20));
  out[4] = reinterpret_cast<VF>(_mm256_permute2f128_ps(s0, s4, 0x31));
  out[5] = reinterpret_cast<VF>(_mm256_permute2f128_ps(s1, s5, 0x31));
  out[6] = reinterpret_cast<VF>(_mm256_permute2f128_ps(s2, s6, 0x31));
  out[7] = reinterpret_cast<VF>(_mm256_permute2f128_ps(s3, s7, 0x31));
}
#else
[[gnu::always_inline]] inline void LoadTransposed(const float* cells, VI offset, int skip,
                                                  VF* out) {
  __m128 a[4], b[4];
  for (int l = 0; l < 4; ++l) {
    a[l] = _mm_loadu_ps(cells + offset[l] + skip);
    b[l] = _mm_loadu_ps(cells + offset[l] + skip + 4);
  }
  _MM_TRANSPOSE4_PS(a[0], a[1], a[2], a[3]);
  _MM_TRANSPOSE4_PS(b[0], b[1], b[2], b[3]);
  for (int k = 0; k < 4; ++k) {
    out[k] = reinterpret_cast<VF>(a[k]);
    out[4 + k] = reinterpret_cast<VF>(b[k]);
  }
}
#endif

// Channels 1 .. 5 of the three-band cell (six floats) at each lane's offset (left) and of the next
// cell along the row (right): the two cells' twelve floats.
[[gnu::always_inline]] inline void CellPairChannels(const float* cells, VI offset, VF* left,
                                                    VF* right) {
  VF lo[8], hi[8];
  LoadTransposed(cells, offset, 0, lo);
  LoadTransposed(cells, offset, 8, hi);
  for (int k = 1; k <= 5; ++k) left[k] = lo[k];
  right[1] = lo[7];
  for (int k = 2; k <= 5; ++k) right[k] = hi[k - 2];
}

// The elevation blended at the taps: Blend(f, t, kCellElevation).
[[gnu::always_inline]] inline VF BlendElevation(const LaneFrame& f, const LaneTaps& t) {
  if (f.cell_stride == 6) {
    // A lane's two cells of a row lie in one load of eight floats (elevations at 0 and 6).
    VF row0[8], row1[8];
    LoadTransposed(f.cells, t.p00, 0, row0);
    LoadTransposed(f.cells, t.p01, 0, row1);
    const VI same_cell = t.p10 == t.p00;  // as in BlendShading
    return Bilinear(t, row0[0], same_cell ? row0[0] : row0[6], row1[0],
                    same_cell ? row1[0] : row1[6]);
  }
  return Blend(f, t, kCellElevation);
}

// The shading's channels (the slopes, then the albedo bands) blended at the taps, indexed by cell
// channel.
[[gnu::always_inline]] inline void BlendShading(const LaneFrame& f, const LaneTaps& t, VF* out) {
  if (f.cell_stride == 6) {
    VF p00[6], p10[6], p01[6], p11[6];
    CellPairChannels(f.cells, t.p00, p00, p10);
    CellPairChannels(f.cells, t.p01, p01, p11);
    // At the map's (or the prepared tiles') last column both taps are the same cell: the floats
    // read past it may be anything (even not a number), so they are not used.
    const VI same_cell = t.p10 == t.p00;
    for (int k = 1; k <= 5; ++k) {
      out[k] =
          Bilinear(t, p00[k], same_cell ? p00[k] : p10[k], p01[k], same_cell ? p01[k] : p11[k]);
    }
    return;
  }
  for (int ch = kCellSlopeEast; ch < kCellAlbedo + f.bands; ++ch) out[ch] = Blend(f, t, ch);
}

struct LaneRays {
  VD dx, dy, dz;
};

// Height of the rays above the surface at depth t (finite in every lane).
[[gnu::always_inline]] inline VD Gap(const LaneFrame& f, const LaneRays& r, VD t) {
  const VD e = f.origin[0] + t * r.dx;
  const VD n = f.origin[1] + t * r.dy;
  const VD x = (e - f.west) * f.inv_res;
  const VD y = (f.north - n) * f.inv_res;
  const VD ground = __builtin_convertvector(BlendElevation(f, TapsOf(f, x, y)), VD);
  return f.origin[2] + t * r.dz - ground;
}

void CastAndShade(const LaneFrame& f, int v0, double* guess_z, double* values, std::uint8_t* hits) {
  VD v, gz;
  for (int l = 0; l < kLanes; ++l) {
    v[l] = static_cast<double>(v0 + l);
    gz[l] = guess_z[l];
  }
  const VD zero = Splat(0.0);
  const VD infinity = Splat(std::numeric_limits<double>::infinity());
  const double tol = f.tolerance_m;
  for (int u = 1; u < f.width; ++u) {
    const double ud = u;
    LaneRays r;
    r.dx = (f.d0[0] + ud * f.d_du[0]) + v * f.d_dv[0];
    r.dy = (f.d0[1] + ud * f.d_du[1]) + v * f.d_dv[1];
    r.dz = (f.d0[2] + ud * f.d_du[2]) + v * f.d_dv[2];
    const VM cast = r.dz <= -1e-9;  // at or above the horizon: black

    // First guess: where the ray meets the level of the neighbouring pixel's hit; then the
    // fixed-point step and up to four secant steps, lane by lane where each is still searching.
    // Lanes not searching keep finite depths, so every lane's samples stay on the map.
    VD t0 = cast ? (gz - f.origin[2]) / r.dz : zero;
    VD g0 = Gap(f, r, t0);
    const VM first_guess = cast & (Abs(g0) < tol);
    VM converged = first_guess;
    VD t = t0;
    VM searching = cast & ~first_guess;
    VD t1 = searching ? t0 - g0 / r.dz : zero;
    VD g1 = Any(searching) ? Gap(f, r, t1) : zero;
    for (int step = 0; step < 4 && Any(searching); ++step) {
      const VM close = searching & (Abs(g1) < tol);
      converged |= close;
      t = close ? t1 : t;
      searching &= ~close;
      const VD slope = (g1 - g0) / (t1 - t0);
      searching &= (slope < 0.25 * r.dz) & (Abs(slope) < infinity);
      // The scalar renderer samples the last step's gap too, but never reads it.
      if (step == 3 || !Any(searching)) break;
      t0 = searching ? t1 : t0;
      g0 = searching ? g1 : g0;
      t1 = searching ? t1 - g1 / slope : t1;
      g1 = Gap(f, r, t1);
    }
    converged &= ~(~first_guess & (t <= 0.0));

    VD px = f.origin[0] + t * r.dx;
    VD py = f.origin[1] + t * r.dy;
    VD pz = f.origin[2] + t * r.dz;
    VM found = converged;
    const VM exact = cast & ~converged;
    if (Any(exact)) {
      const Eigen::Vector3d origin(f.origin[0], f.origin[1], f.origin[2]);
      for (int l = 0; l < kLanes; ++l) {
        if (!exact[l]) continue;
        const auto point = f.terrain->IntersectRay(origin, {r.dx[l], r.dy[l], r.dz[l]});
        if (!point) continue;
        px[l] = point->x();
        py[l] = point->y();
        pz[l] = point->z();
        found[l] = -1;
      }
    }
    const VM hit = found & (px >= f.west) & (px <= f.east) & (py >= f.south) & (py <= f.north);
    for (int l = 0; l < kLanes; ++l) hits[static_cast<std::size_t>(l) * f.width + u] = hit[l] != 0;
    if (!Any(hit)) continue;
    gz = hit ? pz : gz;

    // Shading at the full resolution: albedo and the cells' slope, bilinearly.
    const VD x = hit ? (px - f.west) * f.inv_res : zero;
    const VD y = hit ? (f.north - py) * f.inv_res : zero;
    VF blended[kCellAlbedo + 3] = {};
    BlendShading(f, TapsOf(f, x, y), blended);
    const VD gx = __builtin_convertvector(blended[kCellSlopeEast], VD);
    const VD gy = __builtin_convertvector(blended[kCellSlopeNorth], VD);
    const VD facing = (-gx * f.sun[0] - gy * f.sun[1] + f.sun[2]) / Sqrt(gx * gx + gy * gy + 1.0);
    const VD lambert = zero < facing ? facing : zero;  // std::max(0.0, facing)
    const VD shade = 255.0 * (f.ambient + f.diffuse * lambert) * f.shade_norm;
    VD channel[3];
    if (f.channels == 3) {
      for (int c = 0; c < 3; ++c) {
        channel[c] =
            shade * __builtin_convertvector(blended[kCellAlbedo + (f.bands == 3 ? c : 0)], VD);
      }
    } else if (f.bands == 3) {
      const VD a0 = __builtin_convertvector(blended[kCellAlbedo], VD);
      const VD a1 = __builtin_convertvector(blended[kCellAlbedo + 1], VD);
      const VD a2 = __builtin_convertvector(blended[kCellAlbedo + 2], VD);
      channel[0] = shade * (0.114 * a0 + 0.587 * a1 + 0.299 * a2);
    } else {
      channel[0] = shade * __builtin_convertvector(blended[kCellAlbedo], VD);
    }
    for (int l = 0; l < kLanes; ++l) {
      if (!hit[l]) continue;
      double* out = &values[(static_cast<std::size_t>(l) * f.width + u) * f.channels];
      for (int c = 0; c < f.channels; ++c) out[c] = channel[c][l];
    }
  }
  for (int l = 0; l < kLanes; ++l) guess_z[l] = gz[l];
}

typedef std::uint64_t VU __attribute__((vector_size(8 * kLanes)));

template <typename V>
[[gnu::always_inline]] inline V Load(const double* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// Mix64 (core/random.hpp) in every lane.
[[gnu::always_inline]] inline VU Mix64Lanes(VU x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// A count's 53 high bits as a double, exactly (the conversion of PolarCoordinate). AVX2 has no
// 64-bit integer conversion: the two 32-bit halves go through the mantissa of 2^52 (exact), and
// their sum is exact below 2^53.
[[gnu::always_inline]] inline VD HighBitsToDouble(VU bits) {
  const VU v = bits >> 11;
#if AEROASIS_LANES == 8
  return __builtin_convertvector(v, VD);
#else
  const VU exponent = reinterpret_cast<VU>(Splat(0x1.0p52));
  const VD hi = reinterpret_cast<VD>((v >> 32) | exponent) - 0x1.0p52;
  const VD lo = reinterpret_cast<VD>((v & 0xffffffffULL) | exponent) - 0x1.0p52;
  return hi * 0x1.0p32 + lo;
#endif
}

#if AEROASIS_LANES == 4
// For each pattern of accepted lanes (bit l: lane l), the 32-bit halves of the accepted doubles
// first, in lane order.
constexpr auto kPack = [] {
  std::array<std::array<std::int32_t, 8>, 16> table{};
  for (int pattern = 0; pattern < 16; ++pattern) {
    int next = 0;
    for (int l = 0; l < 4; ++l) {
      if ((pattern >> l & 1) == 0) continue;
      table[pattern][2 * next] = 2 * l;
      table[pattern][2 * next + 1] = 2 * l + 1;
      ++next;
    }
  }
  return table;
}();
#endif

// DrawNormalPairsScalar with the candidates drawn kLanes at a time; they are kept in stream order,
// each advancing the count past it, until `pairs` are accepted. The logarithms stay libm's.
void DrawPolar(std::uint64_t* counter, int pairs, double* deviates) {
  assert(pairs <= kMaxNormalPairs);
  std::array<double, kMaxNormalPairs> xs, ys, ss, logs;
  VU offsets;
  for (int l = 0; l < kLanes; ++l) offsets[l] = 2 * static_cast<std::uint64_t>(l);
  std::uint64_t c = *counter;
  for (int i = 0; i < pairs;) {
    const VU counts = c + offsets;
    const VD x = HighBitsToDouble(Mix64Lanes(counts)) * 0x1.0p-52 - 1.0;
    const VD y = HighBitsToDouble(Mix64Lanes(counts + 1)) * 0x1.0p-52 - 1.0;
    const VD s = x * x + y * y;
    const VM accepted = (s < 1.0) & (s != 0.0);
#if AEROASIS_LANES == 8
    // Room for every lane: the accepted ones packed in order (a register compress, then one store).
    if (i + kLanes <= pairs) {
      const __mmask8 keep = _mm512_test_epi64_mask(reinterpret_cast<__m512i>(accepted),
                                                   reinterpret_cast<__m512i>(accepted));
      _mm512_storeu_pd(&xs[i], _mm512_maskz_compress_pd(keep, reinterpret_cast<__m512d>(x)));
      _mm512_storeu_pd(&ys[i], _mm512_maskz_compress_pd(keep, reinterpret_cast<__m512d>(y)));
      _mm512_storeu_pd(&ss[i], _mm512_maskz_compress_pd(keep, reinterpret_cast<__m512d>(s)));
      i += __builtin_popcount(keep);
      c += 2 * kLanes;
      continue;
    }
#else
    // The same with a permutation per acceptance pattern (AVX2 has no compress).
    if (i + kLanes <= pairs) {
      const int keep = _mm256_movemask_pd(reinterpret_cast<__m256d>(accepted));
      const __m256i order =
          _mm256_loadu_si256(reinterpret_cast<const __m256i*>(kPack[keep].data()));
      auto pack = [&](VD v, double* to) {
        _mm256_storeu_pd(to, _mm256_castps_pd(_mm256_permutevar8x32_ps(
                                 _mm256_castpd_ps(reinterpret_cast<__m256d>(v)), order)));
      };
      pack(x, &xs[i]);
      pack(y, &ys[i]);
      pack(s, &ss[i]);
      i += __builtin_popcount(keep);
      c += 2 * kLanes;
      continue;
    }
#endif
    for (int l = 0; l < kLanes && i < pairs; ++l) {
      xs[i] = x[l];
      ys[i] = y[l];
      ss[i] = s[l];
      i -= static_cast<int>(accepted[l]);  // -1 where accepted
      c += 2;
    }
  }
  for (int i = 0; i < pairs; ++i) logs[i] = std::log(ss[i]);
  int i = 0;
  for (; i + kLanes <= pairs; i += kLanes) {
    const VD f = Sqrt(-2.0 * Load<VD>(&logs[i]) / Load<VD>(&ss[i]));
    const VD dx = Load<VD>(&xs[i]) * f;
    const VD dy = Load<VD>(&ys[i]) * f;
    for (int l = 0; l < kLanes; ++l) {
      deviates[2 * (i + l)] = dx[l];
      deviates[2 * (i + l) + 1] = dy[l];
    }
  }
  for (; i < pairs; ++i) {
    const double f = std::sqrt(-2.0 * logs[i] / ss[i]);
    deviates[2 * i] = xs[i] * f;
    deviates[2 * i + 1] = ys[i] * f;
  }
  *counter = c;
}

// QuantiseLevels, kLanes values at a time.
void QuantiseLanes(const double* values, const double* deviates, double stddev, int n,
                   std::uint8_t* out) {
  int j = 0;
  for (; j + kLanes <= n; j += kLanes) {
    VD level = Load<VD>(values + j);
    if (deviates != nullptr) level += stddev * Load<VD>(deviates + j);
    const VI rounded = __builtin_convertvector(Clamp(level, 0.0, 255.0) + 0.5, VI);
    for (int l = 0; l < kLanes; ++l) out[j + l] = static_cast<std::uint8_t>(rounded[l]);
  }
  for (; j < n; ++j)
    out[j] = Level(values[j], deviates != nullptr ? &deviates[j] : nullptr, stddev);
}
