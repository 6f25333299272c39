//! The one place that decides which build of a hot loop runs.
//!
//! The binary targets the x86-64 baseline (SSE2). Loops that have an AVX2
//! build (four f64 lanes per instruction instead of two) take it when
//! [`avx2`] says so. Both builds give the same results to the bit; the
//! tests compare them.

/// The environment variable that turns the AVX2 builds off, so the two
/// builds can be compared on one machine. A process that sees it says so
/// once on standard error.
const NO_AVX2_VAR: &str = "DHOLE_NO_AVX2";

/// True when the CPU has AVX2 and [`NO_AVX2_VAR`] is not set; always false
/// off x86-64. Asked once per process (the environment lookup takes a
/// lock), so hot code may call it freely.
pub fn avx2() -> bool {
    static AVX2: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVX2.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if std::env::var_os(NO_AVX2_VAR).is_some() {
                eprintln!("note: {NO_AVX2_VAR} is set: the baseline (SSE2) builds of the hot loops run (same results, slower)");
                return false;
            }
            std::arch::is_x86_feature_detected!("avx2")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}
