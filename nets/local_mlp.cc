#include "nets/local_mlp.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "nets/cpu_features.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define PNPBENCH_BF16_KERNEL 1
#define PNPBENCH_BF16_TARGET __attribute__((target("avx512f,avx512bw,avx512vl,avx512bf16")))
#endif

namespace pnpbench {

uint16_t to_bf16(float v) {
  uint32_t u;
  std::memcpy(&u, &v, sizeof u);
  if ((u & 0x7fffffffu) > 0x7f800000u) return static_cast<uint16_t>((u >> 16) | 0x40u);  // NaN stays NaN
  u += 0x7fffu + ((u >> 16) & 1u);
  return static_cast<uint16_t>(u >> 16);
}

float from_bf16(uint16_t b) {
  const uint32_t u = static_cast<uint32_t>(b) << 16;
  float v;
  std::memcpy(&v, &u, sizeof v);
  return v;
}

namespace {

constexpr int kTileRows = 6;    // rows of one micro tile: 6 x 4 accumulators of 16 floats
constexpr int kBlockCols = 64;  // output columns of one packed weight block (4 vectors of 16)

// B [K][N] row-major fp32 -> bf16 [N / 64][K / 2][64][2].
std::vector<uint16_t> pack_bf16(const float* B, int K, int N) {
  std::vector<uint16_t> out(static_cast<size_t>(K) * N);
  size_t i = 0;
  for (int blk = 0; blk < N / kBlockCols; ++blk)
    for (int p = 0; p < K / 2; ++p)
      for (int c = 0; c < kBlockCols; ++c)
        for (int e = 0; e < 2; ++e)
          out[i++] = to_bf16(B[static_cast<size_t>(2 * p + e) * N + blk * kBlockCols + c]);
  return out;
}

struct Scratch {
  std::vector<uint16_t> h1h, h2h;
  std::vector<float> h1, h2;
};
Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

// ---- Portable kernels: the same roundings in plain C++ (the reference of the AVX-512 ones). ----

inline void store(float v, float* dst) { *dst = v; }
inline void store(float v, uint16_t* dst) { *dst = to_bf16(v); }

// h1[r] = leaky(b1 + x[min(r, m - 1)] W1) for r < rows, in fp32 or rounded to bf16; the padded rows repeat
// the last one.
template <typename T>
void layer1_portable(const float* x, int64_t m, int64_t rows, int in_dim, int width, const float* w1,
                     const float* b1, float slope, T* h1) {
  for (int64_t r = 0; r < rows; ++r) {
    const float* xr = x + std::min(r, m - 1) * in_dim;
    for (int c = 0; c < width; ++c) {
      float a = b1[c];
      for (int k = 0; k < in_dim; ++k) a = std::fma(xr[k], w1[k * width + c], a);
      store(std::max(a, slope * a), h1 + r * width + c);
    }
  }
}

// fp32: out = leaky(A W + bias) (kPool false) or mx = max(mx, max over rows of A W) (kPool true), W [K][N].
template <bool kPool>
void gemm_fp32_portable(const float* A, int64_t rows, int K, const float* W, int N, const float* bias,
                        float slope, float* out, float* mx) {
  for (int64_t r = 0; r < rows; ++r)
    for (int n = 0; n < N; ++n) {
      float acc = kPool ? 0.0f : bias[n];
      for (int k = 0; k < K; ++k) acc = std::fma(A[r * K + k], W[static_cast<size_t>(k) * N + n], acc);
      if (kPool) {
        mx[n] = std::max(mx[n], acc);
      } else {
        out[r * N + n] = std::max(acc, slope * acc);
      }
    }
}

// As gemm_fp32_portable in bf16: A and the packed B in bf16, out rounded to bf16.
template <bool kPool>
void gemm_bf16_portable(const uint16_t* A, int64_t rows, int K, const uint16_t* Bp, int N, const float* bias,
                        float slope, uint16_t* out, float* mx) {
  const int kp = K / 2;
  for (int64_t r = 0; r < rows; ++r)
    for (int n = 0; n < N; ++n) {
      const uint16_t* B = Bp + (static_cast<size_t>(n / kBlockCols) * kp * kBlockCols + n % kBlockCols) * 2;
      float acc = kPool ? 0.0f : bias[n];
      for (int p = 0; p < kp; ++p) {
        acc = std::fma(from_bf16(A[r * K + 2 * p]), from_bf16(B[p * kBlockCols * 2]), acc);
        acc = std::fma(from_bf16(A[r * K + 2 * p + 1]), from_bf16(B[p * kBlockCols * 2 + 1]), acc);
      }
      if (kPool) {
        mx[n] = std::max(mx[n], acc);
      } else {
        out[r * N + n] = to_bf16(std::max(acc, slope * acc));
      }
    }
}

#ifdef PNPBENCH_BF16_KERNEL

// GCC 12's _mm512_max_ps starts from _mm512_undefined_ps(), which -Wmaybe-uninitialized misreports.
#if !defined(__clang__)  // clang has no such warning (and warns of the unknown name)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

PNPBENCH_BF16_TARGET inline void store16(__m512 v, float* dst) { _mm512_storeu_ps(dst, v); }
PNPBENCH_BF16_TARGET inline void store16(__m512 v, uint16_t* dst) {
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst), (__m256i)_mm512_cvtneps_pbh(v));
}

template <typename T>
PNPBENCH_BF16_TARGET void layer1_native(const float* x, int64_t m, int64_t rows, int in_dim, int width,
                                        const float* w1, const float* b1, float slope, T* h1) {
  const __m512 s = _mm512_set1_ps(slope);
  for (int64_t r = 0; r < rows; ++r) {
    const float* xr = x + std::min(r, m - 1) * in_dim;
    for (int c = 0; c < width; c += 16) {
      __m512 a = _mm512_loadu_ps(b1 + c);
      for (int k = 0; k < in_dim; ++k)
        a = _mm512_fmadd_ps(_mm512_set1_ps(xr[k]), _mm512_loadu_ps(w1 + k * width + c), a);
      store16(_mm512_max_ps(a, _mm512_mul_ps(a, s)), h1 + r * width + c);
    }
  }
}

// The inner products of one 6-row x 64-column tile: acc[r][v] += A[r] . W[:, c0 + 16 v ...].
// fp32: four loads and six broadcasts per k, the same bits as gemm_fp32_portable.
struct Fp32Tile {
  const float* W;  // [K][N]
  int N;
  PNPBENCH_BF16_TARGET void operator()(const float* a, int K, int c0, __m512 (&acc)[kTileRows][4]) const {
    for (int k = 0; k < K; ++k) {
      const float* wk = W + static_cast<size_t>(k) * N + c0;
      const __m512 w0 = _mm512_loadu_ps(wk), w1 = _mm512_loadu_ps(wk + 16), w2 = _mm512_loadu_ps(wk + 32),
                   w3 = _mm512_loadu_ps(wk + 48);
      for (int r = 0; r < kTileRows; ++r) {
        const __m512 av = _mm512_set1_ps(a[r * K + k]);
        acc[r][0] = _mm512_fmadd_ps(av, w0, acc[r][0]);
        acc[r][1] = _mm512_fmadd_ps(av, w1, acc[r][1]);
        acc[r][2] = _mm512_fmadd_ps(av, w2, acc[r][2]);
        acc[r][3] = _mm512_fmadd_ps(av, w3, acc[r][3]);
      }
    }
  }
};

// bf16: per pair of k, four loads of the packed block (16 KB for K = 128, kept in L1) and six broadcasts;
// each vdpbf16ps does 32 multiply-adds.
struct Bf16Tile {
  const uint16_t* Bp;  // packed [N / 64][K / 2][64][2]
  PNPBENCH_BF16_TARGET void operator()(const uint16_t* a, int K, int c0, __m512 (&acc)[kTileRows][4]) const {
    const int kp = K / 2;
    const uint16_t* B = Bp + static_cast<size_t>(c0 / kBlockCols) * kp * kBlockCols * 2;
    for (int p = 0; p < kp; ++p) {
      const uint16_t* bp = B + static_cast<size_t>(p) * kBlockCols * 2;
      const __m512bh b0 = (__m512bh)_mm512_loadu_si512(bp);
      const __m512bh b1 = (__m512bh)_mm512_loadu_si512(bp + 32);
      const __m512bh b2 = (__m512bh)_mm512_loadu_si512(bp + 64);
      const __m512bh b3 = (__m512bh)_mm512_loadu_si512(bp + 96);
      for (int r = 0; r < kTileRows; ++r) {
        int32_t pair;
        std::memcpy(&pair, a + r * K + 2 * p, sizeof pair);
        const __m512bh av = (__m512bh)_mm512_set1_epi32(pair);
        acc[r][0] = _mm512_dpbf16_ps(acc[r][0], av, b0);
        acc[r][1] = _mm512_dpbf16_ps(acc[r][1], av, b1);
        acc[r][2] = _mm512_dpbf16_ps(acc[r][2], av, b2);
        acc[r][3] = _mm512_dpbf16_ps(acc[r][3], av, b3);
      }
    }
  }
};

// As the portable gemms, with rows a multiple of kTileRows: per 64-column block, 6-row tiles of A stream
// through 24 accumulators (Tile computes their products); then leaky ReLU and store, or the running max.
template <bool kPool, typename T, typename Tile>
PNPBENCH_BF16_TARGET void gemm_native(const T* A, int64_t rows, int K, int N, const Tile& tile,
                                      const float* bias, float slope, T* out, float* mx) {
  const __m512 s = _mm512_set1_ps(slope);
  for (int c0 = 0; c0 < N; c0 += kBlockCols) {
    __m512 init[4], best[4];
    for (int v = 0; v < 4; ++v) {
      init[v] = kPool ? _mm512_setzero_ps() : _mm512_loadu_ps(bias + c0 + 16 * v);
      if (kPool) best[v] = _mm512_loadu_ps(mx + c0 + 16 * v);
    }
    for (int64_t r0 = 0; r0 < rows; r0 += kTileRows) {
      __m512 acc[kTileRows][4];
      for (int r = 0; r < kTileRows; ++r)
        for (int v = 0; v < 4; ++v) acc[r][v] = init[v];
      tile(A + r0 * K, K, c0, acc);
      for (int r = 0; r < kTileRows; ++r)
        for (int v = 0; v < 4; ++v) {
          if (kPool) {
            best[v] = _mm512_max_ps(best[v], acc[r][v]);
          } else {
            store16(_mm512_max_ps(acc[r][v], _mm512_mul_ps(acc[r][v], s)), out + (r0 + r) * N + c0 + 16 * v);
          }
        }
    }
    if (kPool)
      for (int v = 0; v < 4; ++v) _mm512_storeu_ps(mx + c0 + 16 * v, best[v]);
  }
}

// dense_rows on 4-row tiles x 64 columns: 16 accumulators, four broadcasts and four loads per k.
PNPBENCH_BF16_TARGET void dense_native(const float* in, int64_t rows, int K, const float* W, const float* b,
                                       int N, float slope, float* out) {
  const __m512 s = _mm512_set1_ps(slope);
  for (int c0 = 0; c0 < N; c0 += 64) {
    const int vecs = std::min(4, (N - c0) / 16);
    for (int64_t r0 = 0; r0 < rows; r0 += 4) {
      const int nr = static_cast<int>(std::min<int64_t>(4, rows - r0));
      __m512 acc[4][4];
      for (int r = 0; r < 4; ++r)
        for (int v = 0; v < 4; ++v)
          acc[r][v] = v < vecs ? _mm512_loadu_ps(b + c0 + 16 * v) : _mm512_setzero_ps();
      const float* a = in + r0 * K;
      for (int k = 0; k < K; ++k) {
        __m512 w[4];
        for (int v = 0; v < 4; ++v)
          w[v] =
              v < vecs ? _mm512_loadu_ps(W + static_cast<size_t>(k) * N + c0 + 16 * v) : _mm512_setzero_ps();
        for (int r = 0; r < 4; ++r) {
          const __m512 x = _mm512_set1_ps(a[std::min(r, nr - 1) * K + k]);
          for (int v = 0; v < 4; ++v) acc[r][v] = _mm512_fmadd_ps(x, w[v], acc[r][v]);
        }
      }
      for (int r = 0; r < nr; ++r)
        for (int v = 0; v < vecs; ++v) {
          __m512 y = acc[r][v];
          if (slope > 0) y = _mm512_max_ps(y, _mm512_mul_ps(y, s));
          _mm512_storeu_ps(out + (r0 + r) * N + c0 + 16 * v, y);
        }
    }
  }
}

#if !defined(__clang__)
#pragma GCC diagnostic pop
#endif

// ---- AVX2 + FMA fp32 kernels, for CPUs without AVX-512: the same bits as the portable ones. ----
#define PNPBENCH_AVX2_TARGET __attribute__((target("avx2,fma")))

// out[r] = act(bias + A[r] W) for r < rows (act: leaky when kLeaky), or (kPool) mx = max(mx, max over rows
// of A[r] W); A [rows][K] (row r read at A + min(r, rows - 1) * K), W [K][N], N a multiple of 16. 6-row x
// 16-column tiles: 12 accumulators, 2 loads and 6 broadcasts per k; each element is one chain of fused
// multiply-adds over k in order, as in the portable kernels.
template <bool kPool, bool kLeaky>
PNPBENCH_AVX2_TARGET void gemm_avx2(const float* A, int64_t rows, int K, const float* W, int N,
                                    const float* bias, float slope, float* out, float* mx) {
  const __m256 s = _mm256_set1_ps(slope);
  for (int c0 = 0; c0 < N; c0 += 16) {
    __m256 best0 = kPool ? _mm256_loadu_ps(mx + c0) : _mm256_setzero_ps();
    __m256 best1 = kPool ? _mm256_loadu_ps(mx + c0 + 8) : _mm256_setzero_ps();
    const __m256 init0 = kPool ? _mm256_setzero_ps() : _mm256_loadu_ps(bias + c0);
    const __m256 init1 = kPool ? _mm256_setzero_ps() : _mm256_loadu_ps(bias + c0 + 8);
    for (int64_t r0 = 0; r0 < rows; r0 += kTileRows) {
      const int nr = static_cast<int>(std::min<int64_t>(kTileRows, rows - r0));
      const float* a[kTileRows];
      for (int r = 0; r < kTileRows; ++r) a[r] = A + (r0 + std::min(r, nr - 1)) * K;
      __m256 acc[kTileRows][2];
      for (int r = 0; r < kTileRows; ++r) acc[r][0] = init0, acc[r][1] = init1;
      const float* wk = W + c0;
      for (int k = 0; k < K; ++k, wk += N) {
        const __m256 w0 = _mm256_loadu_ps(wk), w1 = _mm256_loadu_ps(wk + 8);
        for (int r = 0; r < kTileRows; ++r) {
          const __m256 x = _mm256_broadcast_ss(a[r] + k);
          acc[r][0] = _mm256_fmadd_ps(x, w0, acc[r][0]);
          acc[r][1] = _mm256_fmadd_ps(x, w1, acc[r][1]);
        }
      }
      for (int r = 0; r < nr; ++r) {
        if (kPool) {
          // max(best, acc) as std::max(best, acc): best unless acc is greater.
          best0 = _mm256_blendv_ps(best0, acc[r][0], _mm256_cmp_ps(best0, acc[r][0], _CMP_LT_OQ));
          best1 = _mm256_blendv_ps(best1, acc[r][1], _mm256_cmp_ps(best1, acc[r][1], _CMP_LT_OQ));
        } else {
          for (int v = 0; v < 2; ++v) {
            __m256 y = acc[r][v];
            // std::max(y, slope y): y unless slope y is greater.
            if (kLeaky) {
              const __m256 sy = _mm256_mul_ps(y, s);
              y = _mm256_blendv_ps(y, sy, _mm256_cmp_ps(y, sy, _CMP_LT_OQ));
            }
            _mm256_storeu_ps(out + (r0 + r) * N + c0 + 8 * v, y);
          }
        }
      }
    }
    if (kPool) {
      _mm256_storeu_ps(mx + c0, best0);
      _mm256_storeu_ps(mx + c0 + 8, best1);
    }
  }
}

// layer1_portable in fp32: h1[r] = leaky(b1 + x[min(r, m - 1)] W1), 16 columns at a time.
PNPBENCH_AVX2_TARGET void layer1_avx2(const float* x, int64_t m, int64_t rows, int in_dim, int width,
                                      const float* w1, const float* b1, float slope, float* h1) {
  const __m256 s = _mm256_set1_ps(slope);
  for (int64_t r = 0; r < rows; ++r) {
    const float* xr = x + std::min(r, m - 1) * in_dim;
    for (int c = 0; c < width; c += 8) {
      __m256 a = _mm256_loadu_ps(b1 + c);
      for (int k = 0; k < in_dim; ++k)
        a = _mm256_fmadd_ps(_mm256_broadcast_ss(xr + k), _mm256_loadu_ps(w1 + k * width + c), a);
      const __m256 sa = _mm256_mul_ps(a, s);
      _mm256_storeu_ps(h1 + r * width + c, _mm256_blendv_ps(a, sa, _mm256_cmp_ps(a, sa, _CMP_LT_OQ)));
    }
  }
}

#endif  // PNPBENCH_BF16_KERNEL

}  // namespace

void dense_rows(const float* in, int64_t rows, int K, const float* W, const float* b, int N, float slope,
                float* out) {
  if (N % 16 != 0) throw std::invalid_argument("dense_rows: N must be a multiple of 16");
#ifdef PNPBENCH_BF16_KERNEL
  if (cpu::avx512()) return dense_native(in, rows, K, W, b, N, slope, out);
  if (cpu::avx2_fma()) {
    if (slope > 0) return gemm_avx2<false, true>(in, rows, K, W, N, b, slope, out, nullptr);
    return gemm_avx2<false, false>(in, rows, K, W, N, b, slope, out, nullptr);
  }
#endif
  for (int64_t r = 0; r < rows; ++r)
    for (int c = 0; c < N; ++c) {
      float acc = b[c];
      for (int k = 0; k < K; ++k) acc = std::fma(in[r * K + k], W[static_cast<size_t>(k) * N + c], acc);
      out[r * N + c] = slope > 0 ? std::max(acc, slope * acc) : acc;
    }
}

LocalMlp::LocalMlp(Precision precision, int in_dim, int width, int pooled, const float* w1, const float* b1,
                   const float* w2, const float* b2, const float* w3, const float* b3, float slope)
    : precision_(precision),
      in_dim_(in_dim),
      width_(width),
      pooled_(pooled),
      slope_(slope),
      portable_(!native(precision)) {
  if (in_dim < 1 || width % kBlockCols != 0 || pooled % kBlockCols != 0 || width < 1 || pooled < 1)
    throw std::invalid_argument("LocalMlp: widths must be positive multiples of 64 (got " +
                                std::to_string(width) + ", " + std::to_string(pooled) + ")");
  w1_.assign(w1, w1 + static_cast<size_t>(in_dim) * width);
  b1_.assign(b1, b1 + width);
  b2_.assign(b2, b2 + width);
  b3_.assign(b3, b3 + pooled);
  if (precision == Precision::kBf16) {
    w2h_ = pack_bf16(w2, width, width);
    w3h_ = pack_bf16(w3, width, pooled);
  } else {
    w2_.assign(w2, w2 + static_cast<size_t>(width) * width);
    w3_.assign(w3, w3 + static_cast<size_t>(width) * pooled);
  }
}

bool LocalMlp::native(Precision precision) {
#ifdef PNPBENCH_BF16_KERNEL
  const bool bf16 = cpu::avx512_bf16();
  return precision == Precision::kBf16 ? bf16 : cpu::avx512() || cpu::avx2_fma();
#else
  (void)precision;
  return false;
#endif
}

const char* LocalMlp::kernel_name(Precision precision) {
  if (precision == Precision::kBf16)
    return native(precision) ? "bf16, AVX-512 BF16 kernel" : "bf16, portable kernel: no AVX-512 BF16";
  return cpu::avx512()     ? "fp32, AVX-512 kernel"
         : cpu::avx2_fma() ? "fp32, AVX2 + FMA kernel (no AVX-512)"
                           : "fp32, portable kernel";
}

void LocalMlp::pool(const float* x, int64_t groups, int64_t m, float* pooled) const {
  if (m < 1) throw std::invalid_argument("LocalMlp::pool: empty groups");
  const int64_t rows = (m + kTileRows - 1) / kTileRows * kTileRows;
  Scratch& s = scratch();
  const size_t size = static_cast<size_t>(rows) * width_;
  const bool bf16 = precision_ == Precision::kBf16;
  if (bf16) {
    s.h1h.resize(size);
    s.h2h.resize(size);
  } else {
    s.h1.resize(size);
    s.h2.resize(size);
  }
  for (int64_t g = 0; g < groups; ++g) {
    const float* xg = x + g * m * in_dim_;
    float* out = pooled + g * pooled_;
    std::fill(out, out + pooled_, -std::numeric_limits<float>::infinity());
    const float *w1 = w1_.data(), *b1 = b1_.data(), *b2 = b2_.data();
#ifdef PNPBENCH_BF16_KERNEL
    if (!portable_ && bf16) {
      layer1_native(xg, m, rows, in_dim_, width_, w1, b1, slope_, s.h1h.data());
      gemm_native<false>(s.h1h.data(), rows, width_, width_, Bf16Tile{w2h_.data()}, b2, slope_, s.h2h.data(),
                         nullptr);
      gemm_native<true>(s.h2h.data(), rows, width_, pooled_, Bf16Tile{w3h_.data()}, nullptr, slope_,
                        static_cast<uint16_t*>(nullptr), out);
    } else if (!portable_ && !cpu::avx512()) {
      layer1_avx2(xg, m, rows, in_dim_, width_, w1, b1, slope_, s.h1.data());
      gemm_avx2<false, true>(s.h1.data(), rows, width_, w2_.data(), width_, b2, slope_, s.h2.data(), nullptr);
      gemm_avx2<true, true>(s.h2.data(), rows, width_, w3_.data(), pooled_, nullptr, slope_, nullptr, out);
    } else if (!portable_) {
      layer1_native(xg, m, rows, in_dim_, width_, w1, b1, slope_, s.h1.data());
      gemm_native<false>(s.h1.data(), rows, width_, width_, Fp32Tile{w2_.data(), width_}, b2, slope_,
                         s.h2.data(), nullptr);
      gemm_native<true>(s.h2.data(), rows, width_, pooled_, Fp32Tile{w3_.data(), pooled_}, nullptr, slope_,
                        static_cast<float*>(nullptr), out);
    } else
#endif
        if (bf16) {
      layer1_portable(xg, m, rows, in_dim_, width_, w1, b1, slope_, s.h1h.data());
      gemm_bf16_portable<false>(s.h1h.data(), rows, width_, w2h_.data(), width_, b2, slope_, s.h2h.data(),
                                nullptr);
      gemm_bf16_portable<true>(s.h2h.data(), rows, width_, w3h_.data(), pooled_, nullptr, slope_, nullptr,
                               out);
    } else {
      layer1_portable(xg, m, rows, in_dim_, width_, w1, b1, slope_, s.h1.data());
      gemm_fp32_portable<false>(s.h1.data(), rows, width_, w2_.data(), width_, b2, slope_, s.h2.data(),
                                nullptr);
      gemm_fp32_portable<true>(s.h2.data(), rows, width_, w3_.data(), pooled_, nullptr, slope_, nullptr, out);
    }
    for (int c = 0; c < pooled_; ++c) out[c] += b3_[c];
  }
}

}  // namespace pnpbench
