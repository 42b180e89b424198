// The shared per-correspondence MLP of the pose networks and its max-pool, and the dense FC layers, for
// inference without LibTorch. Every output is computed from its own row only, with one fused multiply-add
// per term in a fixed order, so a problem's pose depends neither on the batch it comes in nor on the thread
// count (a BLAS product's kernel choice follows the matrix size and thread count; measured here: the last
// bits of a pose moved between 1 and 2 threads).
// Two precisions: kFp32, and kBf16, where layer 1 (4 or 7 inputs) runs in fp32 and its output, the layer-2
// output and the weights of layers 2 and 3 are rounded to bfloat16 (to nearest even) with the two 128-deep
// products accumulated in fp32. On a CPU with AVX-512 BF16 (vdpbf16ps) bf16 does twice the multiply-adds
// per instruction of fp32. Without AVX-512, portable kernels compute the same fp32 bits (bf16: the same
// roundings, summed in a slightly different order); fp32 has AVX2 + FMA kernels with those bits too.
#pragma once

#include <cstdint>
#include <vector>

namespace pnpbench {

enum class Precision { kFp32, kBf16 };

class LocalMlp {
 public:
  // Weights row-major [in, out] and biases, as PoseNetImpl stores them: in_dim -> width -> width -> pooled,
  // leaky ReLU (slope) after the first two layers. width and pooled must be multiples of 64.
  LocalMlp(Precision precision, int in_dim, int width, int pooled, const float* w1, const float* b1,
           const float* w2, const float* b2, const float* w3, const float* b3, float slope);

  // x: groups * m rows of in_dim floats (group g is rows g * m .. g * m + m - 1). Writes groups rows of
  // pooled_dim() floats: the max over each group's rows of the last layer, plus its bias. One thread; the
  // groups are independent, so callers may split them across threads without changing a bit.
  void pool(const float* x, int64_t groups, int64_t m, float* pooled) const;

  int pooled_dim() const { return pooled_; }
  Precision precision() const { return precision_; }
  // True when this CPU runs a vector kernel of `precision` (fp32: AVX-512, else AVX2 + FMA; bf16: AVX-512
  // BF16), else pool() uses the portable one.
  static bool native(Precision precision);
  // The kernel pool() runs for `precision` on this CPU, in words (e.g. "fp32, AVX2 + FMA kernel").
  static const char* kernel_name(Precision precision);
  // For tests: force the portable kernel.
  void set_portable(bool portable) { portable_ = portable || !native(precision_); }

 private:
  Precision precision_;
  int in_dim_, width_, pooled_;
  float slope_;
  bool portable_;
  std::vector<float> w1_, b1_, b2_, b3_;
  std::vector<float> w2_, w3_;  // fp32: row-major [k][n]
  // bf16: layers 2 and 3 packed per block of 64 output columns, [block][k / 2][64][2], so that one 64-byte
  // load holds 16 columns x a pair of consecutive k.
  std::vector<uint16_t> w2h_, w3h_;
};

// A dense fp32 layer: out[r][c] = b[c] + sum over k = 0, 1, ... of in[r][k] W[k][c], one fused multiply-add
// per term in that order, then leaky ReLU (slope) when slope > 0. W is [K, N] row-major, N a multiple of 16.
void dense_rows(const float* in, int64_t rows, int K, const float* W, const float* b, int N, float slope,
                float* out);

// Round-to-nearest-even fp32 -> bf16 bits, and back (exact).
uint16_t to_bf16(float v);
float from_bf16(uint16_t b);

}  // namespace pnpbench
