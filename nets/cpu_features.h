// What the CPU running pnpbench offers to the hand-written kernels of nets/ (local_mlp.cc for inference,
// train_kernels.cc for training): each query names the instruction sets that a kernel's target attribute
// lists, so that a kernel runs only where every instruction it may contain exists. Checked once a process.
#pragma once

namespace pnpbench::cpu {

#if defined(__x86_64__) && defined(__GNUC__)
// The fp32 AVX-512 kernels: 6 x 64 / 16-wide register tiles, FMA, masked and byte/word forms.
inline bool avx512() {
  static const bool has = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                          __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq") &&
                          __builtin_cpu_supports("fma");
  return has;
}
// The bf16 inference kernels: the above and AVX512_BF16's dot products.
inline bool avx512_bf16() {
  static const bool has = avx512() && __builtin_cpu_supports("avx512bf16");
  return has;
}
// The AVX2 kernels, for CPUs without AVX-512.
inline bool avx2_fma() {
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return has;
}
#else
inline bool avx512() { return false; }
inline bool avx512_bf16() { return false; }
inline bool avx2_fma() { return false; }
#endif

}  // namespace pnpbench::cpu
