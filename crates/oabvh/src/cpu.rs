//! The CPU features that choose between a kernel's AVX2 and portable versions, asked in
//! one place. Both versions of every kernel give the same answers; std caches the
//! detection, so each question is one atomic load.

/// AVX2 with FMA: the build's merges, gathers and window searches.
#[inline(always)]
pub(crate) fn avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// [`avx2_fma`] and the bit instructions the wide traversal's AVX2 path is compiled for
/// (POPCNT, BMI1, BMI2, LZCNT).
pub(crate) fn avx2_traversal() -> bool {
    #[cfg(target_arch = "x86_64")]
    return avx2_fma()
        && std::is_x86_feature_detected!("popcnt")
        && std::is_x86_feature_detected!("bmi1")
        && std::is_x86_feature_detected!("bmi2")
        && std::is_x86_feature_detected!("lzcnt");
    #[cfg(not(target_arch = "x86_64"))]
    false
}
