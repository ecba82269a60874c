//! The AVX2 kernels (four values per operation) and the branch-free pattern test they
//! share with the scalar code.

/// Whether `a` has a non-zero where `outside` (per entry, the bits of a value's
/// magnitude where the analysed pattern has no entry) says the pattern has none: a −0.0
/// is a zero, a NaN is not. Branch-free over the whole matrix.
#[inline(always)]
pub(crate) fn any_outside(a: &[f64], outside: &[u64]) -> bool {
    a.iter().zip(outside).fold(0u64, |any, (v, mask)| any | (v.to_bits() & mask)) != 0
}

/// [`any_outside`] compiled for AVX2 (four entries per operation).
///
/// # Safety
/// The processor has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn any_outside_avx2(a: &[f64], outside: &[u64]) -> bool {
    any_outside(a, outside)
}

/// y[start..end] −= factor · x[start..end], four values per operation (separate multiply
/// and subtract, so the rounding is the scalar loop's).
///
/// # Safety
/// The processor has AVX2; `end − start` is a multiple of four and `y` and `x` hold `end`
/// values.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn subtract_scaled_avx2(y: *mut f64, factor: f64, x: *const f64, start: usize, end: usize) {
    use std::arch::x86_64::{_mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_storeu_pd, _mm256_sub_pd};
    let factor = _mm256_set1_pd(factor);
    let mut i = start;
    while i < end {
        // SAFETY: `i + 4 <= end`, within `y` and `x` (the caller's contract).
        unsafe {
            let product = _mm256_mul_pd(factor, _mm256_loadu_pd(x.add(i)));
            _mm256_storeu_pd(y.add(i), _mm256_sub_pd(_mm256_loadu_pd(y.add(i)), product));
        }
        i += 4;
    }
}
