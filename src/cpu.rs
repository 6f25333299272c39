//! What the processor can run beyond the x86-64 baseline the binary is
//! built for, read once per process.

/// Whether the CPU runs AVX2 (four f64 lanes per vector instruction
/// instead of SSE2's two). Always false off x86-64.
pub fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
