// The AVX-512F float vector of the TFeat kernels (see tfeat_kernels_impl.h for the interface),
// shared by the fp32 kernels (tfeat_kernels_avx512.cc) and the reduced-precision ones
// (tfeat_kernels_lowp.cc). Like tfeat_kernels_impl.h it includes nothing: the including file
// brings <immintrin.h> in and switches the target first, and includes it in its anonymous
// namespace.

struct V {
  using R = __m512;
  static constexpr int kWidth = 16;
  static R Zero() { return _mm512_setzero_ps(); }
  static R Load(const float* p) { return _mm512_loadu_ps(p); }
  static void Store(float* p, R v) { _mm512_storeu_ps(p, v); }
  static R Set1(float f) { return _mm512_set1_ps(f); }
  static R Fma(R a, R b, R c) { return _mm512_fmadd_ps(a, b, c); }
  static R Max(R a, R b) { return _mm512_max_ps(a, b); }
  static R Add(R a, R b) { return _mm512_add_ps(a, b); }
  // tanh(x) = sign(x) (1 - 2 / (exp(2|x|) + 1)); exp(2|x|) = 2^t, t = n + f, |f| <= 1/2,
  // 2^f by its degree-6 Taylor polynomial (relative error < 1.3e-7); |x| is clamped at 9
  // where tanh is 1 in float. Absolute error < 3e-7 (tested against std::tanh).
  static R Tanh(R x) {
    const __m512i sign_mask = _mm512_set1_epi32(static_cast<int>(0x80000000u));
    const R a = _mm512_min_ps(_mm512_abs_ps(x), _mm512_set1_ps(9.0f));
    const R t = _mm512_mul_ps(a, _mm512_set1_ps(2.8853900817779268f));  // 2 log2(e)
    const R n = _mm512_roundscale_ps(t, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
    const R f = _mm512_sub_ps(t, n);
    R p = _mm512_set1_ps(1.5403530393381608e-4f);
    p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(1.3333558146428443e-3f));
    p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(9.6181291076284772e-3f));
    p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(5.5504108664821580e-2f));
    p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(2.4022650695910071e-1f));
    p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(6.9314718055994531e-1f));
    p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(1.0f));
    const R e = _mm512_scalef_ps(p, n);
    const R r =
        _mm512_sub_ps(_mm512_set1_ps(1.0f),
                      _mm512_div_ps(_mm512_set1_ps(2.0f), _mm512_add_ps(e, _mm512_set1_ps(1.0f))));
    const __m512i s = _mm512_and_si512(_mm512_castps_si512(x), sign_mask);
    return _mm512_castsi512_ps(_mm512_or_si512(_mm512_castps_si512(r), s));
  }
};
