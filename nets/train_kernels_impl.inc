// The training step of nets/train_kernels.h, included three times by train_kernels.cc: with
// PNPBENCH_TK_NATIVE = 1 under an AVX-512 target, with 2 under an AVX2 + FMA target, and with 0 (portable
// C++). All compute the same bits: every element is the same chain of fused multiply-adds in the same order
// (the tiles differ, the order of each element's terms does not).
// Not a header: no include guard, no includes (train_kernels.cc includes what it needs first).

constexpr int kTileR = 6;   // rows of a register tile
constexpr int kTileC = 64;  // columns of a register tile (4 vectors of 16)

inline float fmaf_(float a, float b, float c) { return __builtin_fmaf(a, b, c); }
inline float leaky_(float v, float slope) { return std::max(v, slope * v); }

// C[i][j] = init_j + sum over p = 0, 1, ..., K - 1 of A(i, p) B[p][j] for i < M, j < N, one fused
// multiply-add per term in that order; init_j = bias[j] (or 0 without bias); then leaky ReLU when
// slope > 0. A(i, p) = A[i * a_i + p * a_p]. N is a multiple of 16.
struct Gemm {
  int64_t M = 0, N = 0, K = 0;
  const float* A = nullptr;
  int64_t a_i = 0, a_p = 0;
  const float* B = nullptr;
  int64_t ldb = 0;
  float* C = nullptr;
  int64_t ldc = 0;
  const float* bias = nullptr;
  float slope = 0;
};

#if PNPBENCH_TK_NATIVE == 1

template <int V>
void gemm_tile(const Gemm& g, int64_t i0, int64_t j0) {
  const int nr = static_cast<int>(std::min<int64_t>(kTileR, g.M - i0));
  const float* a[kTileR];
  for (int r = 0; r < kTileR; ++r) a[r] = g.A + (i0 + std::min(r, nr - 1)) * g.a_i;
  __m512 acc[kTileR][V];
  for (int v = 0; v < V; ++v) {
    const __m512 init = g.bias ? _mm512_loadu_ps(g.bias + j0 + 16 * v) : _mm512_setzero_ps();
    for (int r = 0; r < kTileR; ++r) acc[r][v] = init;
  }
  const float* b = g.B + j0;
  for (int64_t p = 0; p < g.K; ++p, b += g.ldb) {
    __m512 w[V];
    for (int v = 0; v < V; ++v) w[v] = _mm512_loadu_ps(b + 16 * v);
    const int64_t off = p * g.a_p;
    for (int r = 0; r < kTileR; ++r) {
      const __m512 x = _mm512_set1_ps(a[r][off]);
      for (int v = 0; v < V; ++v) acc[r][v] = _mm512_fmadd_ps(x, w[v], acc[r][v]);
    }
  }
  const __m512 s = _mm512_set1_ps(g.slope);
  for (int r = 0; r < nr; ++r)
    for (int v = 0; v < V; ++v) {
      __m512 y = acc[r][v];
      if (g.slope > 0) y = _mm512_max_ps(y, _mm512_mul_ps(y, s));
      _mm512_storeu_ps(g.C + (i0 + r) * g.ldc + j0 + 16 * v, y);
    }
}

void gemm_tile_any(const Gemm& g, int64_t i0, int64_t j0) {
  switch (std::min<int64_t>(4, (g.N - j0) / 16)) {
    case 4:
      return gemm_tile<4>(g, i0, j0);
    case 3:
      return gemm_tile<3>(g, i0, j0);
    case 2:
      return gemm_tile<2>(g, i0, j0);
    default:
      return gemm_tile<1>(g, i0, j0);
  }
}

// best[c] = max over rows i < M of (h W)[i][c] (no bias), arg[c] = the first row that attains it. h is
// [M][K] row-major, W [K][C]. The products are those of gemm_tile; rows are scanned in order.
void pool_argmax(const float* h, int64_t M, int K, const float* W, int C, float* best, int32_t* arg) {
  for (int j0 = 0; j0 < C; j0 += kTileC) {
    __m512 bv[4];
    __m512i iv[4];
    for (int v = 0; v < 4; ++v) {
      bv[v] = _mm512_set1_ps(-std::numeric_limits<float>::infinity());
      iv[v] = _mm512_setzero_si512();
    }
    for (int64_t i0 = 0; i0 < M; i0 += kTileR) {
      const int nr = static_cast<int>(std::min<int64_t>(kTileR, M - i0));
      const float* a[kTileR];
      for (int r = 0; r < kTileR; ++r) a[r] = h + (i0 + std::min(r, nr - 1)) * K;
      __m512 acc[kTileR][4];
      for (int r = 0; r < kTileR; ++r)
        for (int v = 0; v < 4; ++v) acc[r][v] = _mm512_setzero_ps();
      const float* b = W + j0;
      for (int p = 0; p < K; ++p, b += C) {
        const __m512 w0 = _mm512_loadu_ps(b), w1 = _mm512_loadu_ps(b + 16), w2 = _mm512_loadu_ps(b + 32),
                     w3 = _mm512_loadu_ps(b + 48);
        for (int r = 0; r < kTileR; ++r) {
          const __m512 x = _mm512_set1_ps(a[r][p]);
          acc[r][0] = _mm512_fmadd_ps(x, w0, acc[r][0]);
          acc[r][1] = _mm512_fmadd_ps(x, w1, acc[r][1]);
          acc[r][2] = _mm512_fmadd_ps(x, w2, acc[r][2]);
          acc[r][3] = _mm512_fmadd_ps(x, w3, acc[r][3]);
        }
      }
      for (int r = 0; r < nr; ++r) {
        const __m512i row = _mm512_set1_epi32(static_cast<int32_t>(i0 + r));
        for (int v = 0; v < 4; ++v) {
          const __mmask16 gt = _mm512_cmp_ps_mask(acc[r][v], bv[v], _CMP_GT_OQ);
          bv[v] = _mm512_mask_mov_ps(bv[v], gt, acc[r][v]);
          iv[v] = _mm512_mask_mov_epi32(iv[v], gt, row);
        }
      }
    }
    for (int v = 0; v < 4; ++v) {
      _mm512_storeu_ps(best + j0 + 16 * v, bv[v]);
      _mm512_storeu_si512(arg + j0 + 16 * v, iv[v]);
    }
  }
}

#elif PNPBENCH_TK_NATIVE == 2

// 6 rows x 16 columns (two vectors of 8) per register tile: 12 accumulators, 2 of B and 1 broadcast fit the
// 16 registers of AVX2. The 6 x 64 tile of gemm() is four of them.
void gemm_tile_any(const Gemm& g, int64_t i0, int64_t j0) {
  const int nr = static_cast<int>(std::min<int64_t>(kTileR, g.M - i0));
  const float* a[kTileR];
  for (int r = 0; r < kTileR; ++r) a[r] = g.A + (i0 + std::min(r, nr - 1)) * g.a_i;
  const int64_t j1 = std::min(g.N, j0 + kTileC);
  const __m256 s = _mm256_set1_ps(g.slope);
  for (int64_t j = j0; j < j1; j += 16) {
    __m256 acc[kTileR][2];
    const __m256 init0 = g.bias ? _mm256_loadu_ps(g.bias + j) : _mm256_setzero_ps();
    const __m256 init1 = g.bias ? _mm256_loadu_ps(g.bias + j + 8) : _mm256_setzero_ps();
    for (int r = 0; r < kTileR; ++r) acc[r][0] = init0, acc[r][1] = init1;
    const float* b = g.B + j;
    for (int64_t p = 0; p < g.K; ++p, b += g.ldb) {
      const __m256 w0 = _mm256_loadu_ps(b), w1 = _mm256_loadu_ps(b + 8);
      const int64_t off = p * g.a_p;
      for (int r = 0; r < kTileR; ++r) {
        const __m256 x = _mm256_broadcast_ss(a[r] + off);
        acc[r][0] = _mm256_fmadd_ps(x, w0, acc[r][0]);
        acc[r][1] = _mm256_fmadd_ps(x, w1, acc[r][1]);
      }
    }
    for (int r = 0; r < nr; ++r)
      for (int v = 0; v < 2; ++v) {
        __m256 y = acc[r][v];
        if (g.slope > 0) y = _mm256_max_ps(y, _mm256_mul_ps(y, s));
        _mm256_storeu_ps(g.C + (i0 + r) * g.ldc + j + 8 * v, y);
      }
  }
}

// As the AVX-512 pool_argmax, 16 columns at a time; rows are scanned in order for every column.
void pool_argmax(const float* h, int64_t M, int K, const float* W, int C, float* best, int32_t* arg) {
  for (int j0 = 0; j0 < C; j0 += 16) {
    __m256 bv[2] = {_mm256_set1_ps(-std::numeric_limits<float>::infinity()),
                    _mm256_set1_ps(-std::numeric_limits<float>::infinity())};
    __m256 iv[2] = {_mm256_setzero_ps(), _mm256_setzero_ps()};  // row indices, as int32 bits
    for (int64_t i0 = 0; i0 < M; i0 += kTileR) {
      const int nr = static_cast<int>(std::min<int64_t>(kTileR, M - i0));
      const float* a[kTileR];
      for (int r = 0; r < kTileR; ++r) a[r] = h + (i0 + std::min(r, nr - 1)) * K;
      __m256 acc[kTileR][2];
      for (int r = 0; r < kTileR; ++r) acc[r][0] = acc[r][1] = _mm256_setzero_ps();
      const float* b = W + j0;
      for (int p = 0; p < K; ++p, b += C) {
        const __m256 w0 = _mm256_loadu_ps(b), w1 = _mm256_loadu_ps(b + 8);
        for (int r = 0; r < kTileR; ++r) {
          const __m256 x = _mm256_broadcast_ss(a[r] + p);
          acc[r][0] = _mm256_fmadd_ps(x, w0, acc[r][0]);
          acc[r][1] = _mm256_fmadd_ps(x, w1, acc[r][1]);
        }
      }
      for (int r = 0; r < nr; ++r) {
        const __m256 row = _mm256_castsi256_ps(_mm256_set1_epi32(static_cast<int32_t>(i0 + r)));
        for (int v = 0; v < 2; ++v) {
          const __m256 gt = _mm256_cmp_ps(acc[r][v], bv[v], _CMP_GT_OQ);
          bv[v] = _mm256_blendv_ps(bv[v], acc[r][v], gt);
          iv[v] = _mm256_blendv_ps(iv[v], row, gt);
        }
      }
    }
    for (int v = 0; v < 2; ++v) {
      _mm256_storeu_ps(best + j0 + 8 * v, bv[v]);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(arg + j0 + 8 * v), _mm256_castps_si256(iv[v]));
    }
  }
}

#else  // portable

void gemm_tile_any(const Gemm& g, int64_t i0, int64_t j0) {
  const int64_t i1 = std::min(g.M, i0 + kTileR), j1 = std::min(g.N, j0 + kTileC);
  for (int64_t i = i0; i < i1; ++i)
    for (int64_t j = j0; j < j1; ++j) {
      float acc = g.bias ? g.bias[j] : 0.0f;
      for (int64_t p = 0; p < g.K; ++p) acc = fmaf_(g.A[i * g.a_i + p * g.a_p], g.B[p * g.ldb + j], acc);
      g.C[i * g.ldc + j] = g.slope > 0 ? leaky_(acc, g.slope) : acc;
    }
}

void pool_argmax(const float* h, int64_t M, int K, const float* W, int C, float* best, int32_t* arg) {
  for (int c = 0; c < C; ++c) {
    best[c] = -std::numeric_limits<float>::infinity();
    arg[c] = 0;
  }
  std::vector<float> row(C);
  for (int64_t i = 0; i < M; ++i) {
    std::fill(row.begin(), row.end(), 0.0f);
    for (int p = 0; p < K; ++p)
      for (int c = 0; c < C; ++c) row[c] = fmaf_(h[i * K + p], W[static_cast<size_t>(p) * C + c], row[c]);
    for (int c = 0; c < C; ++c)
      if (row[c] > best[c]) {
        best[c] = row[c];
        arg[c] = static_cast<int32_t>(i);
      }
  }
}

#endif

// Runs g's tiles, split across `threads` (each output element is computed by one thread).
void gemm(const Gemm& g, int threads) {
  if (g.M <= 0 || g.N <= 0) return;
  const int64_t ti = (g.M + kTileR - 1) / kTileR, tj = (g.N + kTileC - 1) / kTileC, tiles = ti * tj;
  if (threads > 1 && tiles > 1) {
#pragma omp parallel for num_threads(threads) schedule(static)
    for (int64_t t = 0; t < tiles; ++t) gemm_tile_any(g, t / tj * kTileR, t % tj * kTileC);
  } else {
    for (int64_t t = 0; t < tiles; ++t) gemm_tile_any(g, t / tj * kTileR, t % tj * kTileC);
  }
}

// y[k] = a x[k] + y[k] (fused), k < n.
inline void axpy(float a, const float* x, float* y, int n) {
  for (int k = 0; k < n; ++k) y[k] = fmaf_(a, x[k], y[k]);
}

// dz = dh where h > 0, else slope * dh (the backward of y = leaky(z) from y, as LibTorch's).
inline void leaky_backward(const float* h, float* d, int64_t n, float slope) {
  for (int64_t k = 0; k < n; ++k) d[k] = h[k] > 0 ? d[k] : d[k] * slope;
}

// out[j] = sum over rows r < rows (in order) of a[r][j].
inline void column_sums(const float* a, int64_t rows, int n, float* out) {
  std::fill(out, out + n, 0.0f);
  for (int64_t r = 0; r < rows; ++r)
    for (int j = 0; j < n; ++j) out[j] += a[r * n + j];
}

// dst[j][i] = src[i][j], src [rows][cols], in 32 x 32 blocks.
inline void transpose(const float* src, int64_t rows, int64_t cols, float* dst) {
  constexpr int64_t kB = 32;
  for (int64_t i0 = 0; i0 < rows; i0 += kB)
    for (int64_t j0 = 0; j0 < cols; j0 += kB) {
      const int64_t i1 = std::min(rows, i0 + kB), j1 = std::min(cols, j0 + kB);
      for (int64_t i = i0; i < i1; ++i)
        for (int64_t j = j0; j < j1; ++j) dst[j * rows + i] = src[i * cols + j];
    }
}

// The forward pass of the shared MLP and max-pool on sample s, keeping what its backward needs.
void local_forward(const NetParams& P, const Dims& d, const float* input, int s, SampleState* st,
                   float* pooled) {
  thread_local std::vector<float> h1, h2, best;
  thread_local std::vector<int32_t> arg, pos;
  h1.resize(static_cast<size_t>(d.rows) * kLocalWidth);
  h2.resize(static_cast<size_t>(d.rows) * kLocalWidth);
  best.resize(d.C);
  arg.resize(d.C);
  pos.resize(d.rows);
  st->count = 0;
  for (int gl = 0; gl < d.gps; ++gl) {
    const float* x = input + (static_cast<size_t>(s) * d.gps + gl) * d.rows * d.dim;
    Gemm l1;
    l1.M = d.rows, l1.N = kLocalWidth, l1.K = d.dim, l1.A = x, l1.a_i = d.dim, l1.a_p = 1;
    l1.B = P.local1_w.data(), l1.ldb = kLocalWidth, l1.C = h1.data(), l1.ldc = kLocalWidth;
    l1.bias = P.local1_b.data(), l1.slope = kLeakySlope;
    gemm(l1, 1);
    Gemm l2 = l1;
    l2.K = kLocalWidth, l2.A = h1.data(), l2.a_i = kLocalWidth, l2.B = P.local2_w.data(), l2.C = h2.data();
    l2.bias = P.local2_b.data();
    gemm(l2, 1);
    pool_argmax(h2.data(), d.rows, kLocalWidth, P.local3_w.data(), d.C, best.data(), arg.data());
    float* out = pooled + (static_cast<size_t>(s) * d.gps + gl) * d.C;
    for (int c = 0; c < d.C; ++c) out[c] = best[c] + P.local3_b[c];
    // The active rows of this cluster, in row order, appended to the sample's.
    std::fill(pos.begin(), pos.end(), -1);
    for (int c = 0; c < d.C; ++c) pos[arg[c]] = 0;
    for (int64_t r = 0; r < d.rows; ++r) {
      if (pos[r] < 0) continue;
      const int a = st->count++;
      pos[r] = a;
      std::copy(x + r * d.dim, x + (r + 1) * d.dim, st->x.data() + static_cast<size_t>(a) * d.dim);
      std::copy(h1.data() + r * kLocalWidth, h1.data() + (r + 1) * kLocalWidth,
                st->h1.data() + static_cast<size_t>(a) * kLocalWidth);
      std::copy(h2.data() + r * kLocalWidth, h2.data() + (r + 1) * kLocalWidth,
                st->h2.data() + static_cast<size_t>(a) * kLocalWidth);
    }
    for (int c = 0; c < d.C; ++c) st->act_of[static_cast<size_t>(gl) * d.C + c] = pos[arg[c]];
  }
}

// The backward pass of the shared MLP and max-pool on sample s: its parts of the local gradients, laid
// out as d.part_* say, from dpool [gps][C] (the gradient of its pooled features). w2t: local2_w
// transposed, w3t: local3_w transposed ([C][128]).
void local_backward(const NetParams& P, const Dims& d, const float* dpool, const float* w2t, const float* w3t,
                    const SampleState& st, float* part) {
  thread_local std::vector<float> dh2, dh1;
  const int na = st.count;
  dh2.assign(static_cast<size_t>(na) * kLocalWidth, 0.0f);
  dh1.resize(static_cast<size_t>(na) * kLocalWidth);
  float* dw3t = part + d.off_w3t;
  std::fill(dw3t, dw3t + static_cast<size_t>(d.C) * kLocalWidth, 0.0f);
  float* db3 = part + d.off_b3;
  std::fill(db3, db3 + d.C, 0.0f);
  for (int gl = 0; gl < d.gps; ++gl)
    for (int c = 0; c < d.C; ++c) {
      const float g = dpool[static_cast<size_t>(gl) * d.C + c];
      const int a = st.act_of[static_cast<size_t>(gl) * d.C + c];
      axpy(g, w3t + static_cast<size_t>(c) * kLocalWidth, dh2.data() + static_cast<size_t>(a) * kLocalWidth,
           kLocalWidth);
      axpy(g, st.h2.data() + static_cast<size_t>(a) * kLocalWidth,
           dw3t + static_cast<size_t>(c) * kLocalWidth, kLocalWidth);
      db3[c] += g;
    }
  leaky_backward(st.h2.data(), dh2.data(), static_cast<int64_t>(na) * kLocalWidth, kLeakySlope);
  // dW2 = h1^T dz2, db2, dh1 = dz2 W2^T.
  Gemm w2;
  w2.M = kLocalWidth, w2.N = kLocalWidth, w2.K = na, w2.A = st.h1.data(), w2.a_i = 1, w2.a_p = kLocalWidth;
  w2.B = dh2.data(), w2.ldb = kLocalWidth, w2.C = part + d.off_w2, w2.ldc = kLocalWidth;
  gemm(w2, 1);
  column_sums(dh2.data(), na, kLocalWidth, part + d.off_b2);
  Gemm h1;
  h1.M = na, h1.N = kLocalWidth, h1.K = kLocalWidth, h1.A = dh2.data(), h1.a_i = kLocalWidth, h1.a_p = 1;
  h1.B = w2t, h1.ldb = kLocalWidth, h1.C = dh1.data(), h1.ldc = kLocalWidth;
  gemm(h1, 1);
  leaky_backward(st.h1.data(), dh1.data(), static_cast<int64_t>(na) * kLocalWidth, kLeakySlope);
  // dW1 = x^T dz1, db1.
  Gemm w1;
  w1.M = d.dim, w1.N = kLocalWidth, w1.K = na, w1.A = st.x.data(), w1.a_i = 1, w1.a_p = d.dim;
  w1.B = dh1.data(), w1.ldb = kLocalWidth, w1.C = part + d.off_w1, w1.ldc = kLocalWidth;
  gemm(w1, 1);
  column_sums(dh1.data(), na, kLocalWidth, part + d.off_b1);
}

// kGeneric's forward pass over the clusters of sample s, from its cluster features pooled [n][C]: the MLP on
// z = [feature, keypoint] (the keypoint from the cluster's first input row), 131 -> 128 (leaky ReLU) ->
// 256, and the max over the clusters plus the bias into global [256] (the sum as LocalMlp::pool's and
// dense_rows', so that inference computes the same bits). Keeps z, c1 and the maximising clusters.
void cluster_forward(const NetParams& P, const Dims& d, const float* input, int s, const float* pooled,
                     SampleState* st, float* global) {
  thread_local std::vector<float> best;
  best.resize(kGlobalPooled);
  for (int k = 0; k < d.n; ++k) {
    float* z = st->z.data() + static_cast<size_t>(k) * kClusterIn;
    std::copy(pooled + static_cast<size_t>(k) * d.C, pooled + static_cast<size_t>(k + 1) * d.C, z);
    const float* x = input + ((static_cast<size_t>(s) * d.n + k) * d.rows) * d.dim;
    std::copy(x, x + 3, z + d.C);
  }
  Gemm c1;
  c1.M = d.n, c1.N = kClusterWidth, c1.K = kClusterIn, c1.A = st->z.data(), c1.a_i = kClusterIn, c1.a_p = 1;
  c1.B = P.cluster1_w.data(), c1.ldb = kClusterWidth, c1.C = st->c1.data(), c1.ldc = kClusterWidth;
  c1.bias = P.cluster1_b.data(), c1.slope = kLeakySlope;
  gemm(c1, 1);
  pool_argmax(st->c1.data(), d.n, kClusterWidth, P.cluster2_w.data(), kGlobalPooled, best.data(),
              st->cluster_of.data());
  for (int c = 0; c < kGlobalPooled; ++c) global[c] = best[c] + P.cluster2_b[c];
}

// Its backward pass: from dglobal [256], the sample's parts of the cluster MLP's gradients and
// st->dcluster, the gradient of its cluster features. c1t: cluster1_w transposed ([128][131]), c2t:
// cluster2_w transposed ([256][128]).
void cluster_backward(const Dims& d, const float* dglobal, const float* c1t, const float* c2t,
                      SampleState* st, float* part) {
  thread_local std::vector<float> dc1;
  dc1.assign(static_cast<size_t>(d.n) * kClusterWidth, 0.0f);
  float* dc2t = part + d.off_c2t;
  std::fill(dc2t, dc2t + static_cast<size_t>(kGlobalPooled) * kClusterWidth, 0.0f);
  float* db2 = part + d.off_c2b;
  std::fill(db2, db2 + kGlobalPooled, 0.0f);
  for (int c = 0; c < kGlobalPooled; ++c) {
    const float g = dglobal[c];
    const int k = st->cluster_of[c];
    axpy(g, c2t + static_cast<size_t>(c) * kClusterWidth, dc1.data() + static_cast<size_t>(k) * kClusterWidth,
         kClusterWidth);
    axpy(g, st->c1.data() + static_cast<size_t>(k) * kClusterWidth,
         dc2t + static_cast<size_t>(c) * kClusterWidth, kClusterWidth);
    db2[c] += g;
  }
  leaky_backward(st->c1.data(), dc1.data(), int64_t{d.n} * kClusterWidth, kLeakySlope);
  Gemm w1;  // dW = z^T dz1
  w1.M = kClusterIn, w1.N = kClusterWidth, w1.K = d.n, w1.A = st->z.data(), w1.a_i = 1, w1.a_p = kClusterIn;
  w1.B = dc1.data(), w1.ldb = kClusterWidth, w1.C = part + d.off_c1w, w1.ldc = kClusterWidth;
  gemm(w1, 1);
  column_sums(dc1.data(), d.n, kClusterWidth, part + d.off_c1b);
  Gemm dz;  // dz = dz1 W^T, its first C columns (the keypoint's are an input's)
  dz.M = d.n, dz.N = d.C, dz.K = kClusterWidth, dz.A = dc1.data(), dz.a_i = kClusterWidth, dz.a_p = 1;
  dz.B = c1t, dz.ldb = kClusterIn, dz.C = st->dcluster.data(), dz.ldc = d.C;
  gemm(dz, 1);
}

// sum[e] = parts[0][e] + parts[1][e] + ... in sample order, e < n.
void reduce_parts(const std::vector<SampleState>& samples, int64_t n, float* sum, int threads) {
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int64_t e0 = 0; e0 < n; e0 += 1024) {
    const int64_t e1 = std::min(n, e0 + 1024);
    std::copy(samples[0].part.data() + e0, samples[0].part.data() + e1, sum + e0);
    for (size_t s = 1; s < samples.size(); ++s) {
      const float* p = samples[s].part.data();
      for (int64_t e = e0; e < e1; ++e) sum[e] += p[e];
    }
  }
}

double step_impl(const NetParams& P, const float* input, const float* target, const float* keypoints,
                 BatchShape shape, int threads, NetParams* G, TrainWorkspace* ws) {
  const Dims d = make_dims(P, shape);
  const int B = shape.batch;
  ws->prepare(d, B);
  // Shared MLP and max-pool, one sample per task.
  float* pooled = ws->pooled.data();
  // kGeneric: then the cluster MLP and the max-pool over the clusters, on the same thread.
  float* const fc_in = d.generic ? ws->global.data() : pooled;
  float* const dfc_in = d.generic ? ws->dglobal.data() : ws->dpool.data();
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int s = 0; s < B; ++s) {
    local_forward(P, d, input, s, &ws->samples[s], pooled);
    if (d.generic)
      cluster_forward(P, d, input, s, pooled + static_cast<size_t>(s) * d.n * d.C, &ws->samples[s],
                      fc_in + static_cast<size_t>(s) * kGlobalPooled);
  }

  // FC layers, on one thread: about 4 % of the work, in many small products whose barriers would cost
  // more than they save on a loaded machine.
  const int GI = P.global_in;
  Gemm f1;
  f1.M = B, f1.N = kFc1, f1.K = GI, f1.A = fc_in, f1.a_i = GI, f1.a_p = 1, f1.B = P.fc1_w.data();
  f1.ldb = kFc1, f1.C = ws->a1.data(), f1.ldc = kFc1, f1.bias = P.fc1_b.data(), f1.slope = kLeakySlope;
  gemm(f1, 1);
  Gemm f2;
  f2.M = B, f2.N = kFc2, f2.K = kFc1, f2.A = ws->a1.data(), f2.a_i = kFc1, f2.a_p = 1;
  f2.B = P.fc2_w.data(), f2.ldb = kFc2, f2.C = ws->a2.data(), f2.ldc = kFc2, f2.bias = P.fc2_b.data();
  f2.slope = kLeakySlope;
  gemm(f2, 1);
  for (int k = 0; k < kFc2; ++k)
    for (int o = 0; o < kOutPad; ++o)
      ws->fc3p[k * kOutPad + o] = o < kNetOutputs ? P.fc3_w[k * kNetOutputs + o] : 0.0f;
  for (int o = 0; o < kOutPad; ++o) ws->fc3bp[o] = o < kNetOutputs ? P.fc3_b[o] : 0.0f;
  Gemm f3;
  f3.M = B, f3.N = kOutPad, f3.K = kFc2, f3.A = ws->a2.data(), f3.a_i = kFc2, f3.a_p = 1;
  f3.B = ws->fc3p.data(), f3.ldb = kOutPad, f3.C = ws->out.data(), f3.ldc = kOutPad,
  f3.bias = ws->fc3bp.data();
  gemm(f3, 1);

  // Loss and its gradient with respect to the outputs.
  const double loss = loss_backward(ws->out.data(), target, keypoints, B, d.n, d.generic, ws->dout.data());

  // FC backward.
  Gemm g3;  // dW3 = a2^T dout (16 columns, 7 kept)
  g3.M = kFc2, g3.N = kOutPad, g3.K = B, g3.A = ws->a2.data(), g3.a_i = 1, g3.a_p = kFc2;
  g3.B = ws->dout.data(), g3.ldb = kOutPad, g3.C = ws->tmp.data(), g3.ldc = kOutPad;
  gemm(g3, 1);
  for (int k = 0; k < kFc2; ++k)
    for (int o = 0; o < kNetOutputs; ++o) G->fc3_w[k * kNetOutputs + o] = ws->tmp[k * kOutPad + o];
  column_sums(ws->dout.data(), B, kOutPad, ws->tmp.data());
  std::copy(ws->tmp.data(), ws->tmp.data() + kNetOutputs, G->fc3_b.data());
  transpose(P.fc3_w.data(), kFc2, kNetOutputs, ws->fc3t.data());  // [7][256]
  Gemm d2;                                                        // da2 = dout W3^T
  d2.M = B, d2.N = kFc2, d2.K = kNetOutputs, d2.A = ws->dout.data(), d2.a_i = kOutPad, d2.a_p = 1;
  d2.B = ws->fc3t.data(), d2.ldb = kFc2, d2.C = ws->da2.data(), d2.ldc = kFc2;
  gemm(d2, 1);
  leaky_backward(ws->a2.data(), ws->da2.data(), int64_t{B} * kFc2, kLeakySlope);
  Gemm g2;  // dW2 = a1^T dz2
  g2.M = kFc1, g2.N = kFc2, g2.K = B, g2.A = ws->a1.data(), g2.a_i = 1, g2.a_p = kFc1;
  g2.B = ws->da2.data(), g2.ldb = kFc2, g2.C = G->fc2_w.data(), g2.ldc = kFc2;
  gemm(g2, 1);
  column_sums(ws->da2.data(), B, kFc2, G->fc2_b.data());
  transpose(P.fc2_w.data(), kFc1, kFc2, ws->fc2t.data());  // [256][512]
  Gemm d1;                                                 // da1 = dz2 W2^T
  d1.M = B, d1.N = kFc1, d1.K = kFc2, d1.A = ws->da2.data(), d1.a_i = kFc2, d1.a_p = 1;
  d1.B = ws->fc2t.data(), d1.ldb = kFc1, d1.C = ws->da1.data(), d1.ldc = kFc1;
  gemm(d1, 1);
  leaky_backward(ws->a1.data(), ws->da1.data(), int64_t{B} * kFc1, kLeakySlope);
  Gemm g1;  // dW1 = f0^T dz1
  g1.M = GI, g1.N = kFc1, g1.K = B, g1.A = fc_in, g1.a_i = 1, g1.a_p = GI;
  g1.B = ws->da1.data(), g1.ldb = kFc1, g1.C = G->fc1_w.data(), g1.ldc = kFc1;
  gemm(g1, 1);
  column_sums(ws->da1.data(), B, kFc1, G->fc1_b.data());
  transpose(P.fc1_w.data(), GI, kFc1, ws->fc1t.data());  // [512][GI]
  Gemm d0;                                               // dpool (kGeneric: dglobal) = dz1 W1^T
  d0.M = B, d0.N = GI, d0.K = kFc1, d0.A = ws->da1.data(), d0.a_i = kFc1, d0.a_p = 1;
  d0.B = ws->fc1t.data(), d0.ldb = GI, d0.C = dfc_in, d0.ldc = GI;
  gemm(d0, 1);

  // Local backward, one sample per task, then the parts summed in sample order.
  transpose(P.local2_w.data(), kLocalWidth, kLocalWidth, ws->w2t.data());
  transpose(P.local3_w.data(), kLocalWidth, d.C, ws->w3t.data());
  if (d.generic) {
    transpose(P.cluster1_w.data(), kClusterIn, kClusterWidth, ws->c1t.data());
    transpose(P.cluster2_w.data(), kClusterWidth, kGlobalPooled, ws->c2t.data());
  }
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int s = 0; s < B; ++s) {
    SampleState& st = ws->samples[s];
    const float* dpool = dfc_in + static_cast<size_t>(s) * GI;
    if (d.generic) {
      cluster_backward(d, dpool, ws->c1t.data(), ws->c2t.data(), &st, st.part.data());
      dpool = st.dcluster.data();
    }
    local_backward(P, d, dpool, ws->w2t.data(), ws->w3t.data(), st, st.part.data());
  }
  reduce_parts(ws->samples, d.part_size, ws->sum.data(), threads);
  const float* sum = ws->sum.data();
  std::copy(sum + d.off_w1, sum + d.off_w1 + G->local1_w.size(), G->local1_w.data());
  std::copy(sum + d.off_b1, sum + d.off_b1 + kLocalWidth, G->local1_b.data());
  std::copy(sum + d.off_w2, sum + d.off_w2 + G->local2_w.size(), G->local2_w.data());
  std::copy(sum + d.off_b2, sum + d.off_b2 + kLocalWidth, G->local2_b.data());
  transpose(sum + d.off_w3t, d.C, kLocalWidth, G->local3_w.data());
  std::copy(sum + d.off_b3, sum + d.off_b3 + d.C, G->local3_b.data());
  if (d.generic) {
    std::copy(sum + d.off_c1w, sum + d.off_c1w + G->cluster1_w.size(), G->cluster1_w.data());
    std::copy(sum + d.off_c1b, sum + d.off_c1b + kClusterWidth, G->cluster1_b.data());
    transpose(sum + d.off_c2t, kGlobalPooled, kClusterWidth, G->cluster2_w.data());
    std::copy(sum + d.off_c2b, sum + d.off_c2b + kGlobalPooled, G->cluster2_b.data());
  }
  return loss;
}

// Elementwise, over all parameters as one index range split across the threads (each element is
// updated by one thread, so the thread count changes nothing).
void adam_impl(NetParams* params, const NetParams& grads, double lr, AdamState* state, int threads) {
  ++state->step;
  constexpr double kBeta1 = 0.9, kBeta2 = 0.999, kEps = 1e-8;
  const double bc1 = 1 - std::pow(kBeta1, static_cast<double>(state->step));
  const double bc2 = 1 - std::pow(kBeta2, static_cast<double>(state->step));
  const float b1 = static_cast<float>(kBeta1), b2 = static_cast<float>(kBeta2);
  const float one_b1 = static_cast<float>(1 - kBeta1), one_b2 = static_cast<float>(1 - kBeta2);
  const float sqrt_bc2 = static_cast<float>(std::sqrt(bc2)), eps = static_cast<float>(kEps);
  const float neg_step = static_cast<float>(-lr / bc1);
  struct Span {
    float *p, *m, *v;
    const float* g;
    int64_t begin, end;  // in the joint index range
  };
  std::vector<Span> spans;
  auto p = params->tensors();
  const auto g = grads.tensors();
  auto m = state->exp_avg.tensors(), v = state->exp_avg_sq.tensors();
  int64_t total = 0;
  for (size_t t = 0; t < p.size(); ++t) {
    const int64_t n = static_cast<int64_t>(p[t].second->size());
    spans.push_back({p[t].second->data(), m[t].second->data(), v[t].second->data(), g[t].second->data(),
                     total, total + n});
    total += n;
  }
#pragma omp parallel num_threads(threads)
  {
    const int64_t nt = omp_get_num_threads(), id = omp_get_thread_num();
    const int64_t lo = total * id / nt, hi = total * (id + 1) / nt;
    for (const Span& s : spans) {
      const int64_t a = std::max(lo, s.begin) - s.begin, b = std::min(hi, s.end) - s.begin;
      float *pp = s.p, *mm = s.m, *vv = s.v;
      const float* gg = s.g;
      for (int64_t e = a; e < b; ++e) {
        const float gv = gg[e];
        mm[e] = fmaf_(one_b1, gv, mm[e] * b1);
        vv[e] = vv[e] * b2 + one_b2 * gv * gv;
        const float denom = std::sqrt(vv[e]) / sqrt_bc2 + eps;
        pp[e] = fmaf_(neg_step, mm[e] / denom, pp[e]);
      }
    }
  }
}
