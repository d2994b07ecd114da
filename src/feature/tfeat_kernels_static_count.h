// ForStaticCount<N>(n, f): calls f(std::integral_constant<int, n>()) for a run-time 0 < n <= N,
// so that a remainder block gets a compile-time size. Included by the kernel files inside their
// target region (like tfeat_kernels_impl.h it includes nothing).

template <int N, class F>
inline void ForStaticCount(int n, F&& f) {
  if constexpr (N > 0) {
    if (n == N) {
      f(std::integral_constant<int, N>());
    } else {
      ForStaticCount<N - 1>(n, f);
    }
  }
}
