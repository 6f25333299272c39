//! What the processor can run beyond the x86-64 baseline the binary is
//! built for.

/// Whether to run the AVX2 builds of the hot loops: the CPU has AVX2 (four
/// f64 lanes per vector instruction instead of SSE2's two) and the
/// environment does not set `DHOLE_NO_AVX2`. The two builds give the same
/// results to the bit; the variable is there to compare them. Always false
/// off x86-64.
pub fn use_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::env::var_os("DHOLE_NO_AVX2").is_none()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`use_avx2`], asked once per process: for hot code that has no place
/// to keep the answer (the environment lookup takes a lock).
pub fn avx2() -> bool {
    static AVX2: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVX2.get_or_init(use_avx2)
}
