//! Sine and cosine of one angle with one shared argument reduction: the generated
//! kinematics needs both of every coordinate on every evaluation, and `f64::sin_cos`
//! computes them as two independent library calls, each reducing the argument again.
//!
//! The method is fdlibm's, as musl carries it: Cody–Waite reduction by π/2 with a
//! three-part π/2 (medium-size arguments), then the minimax kernels `__sin` and `__cos`
//! on [−π/4, π/4], both with the reduction's tail. Errors stay below one unit in the
//! last place; `tests/trig.rs` checks the results against `f64::sin` and `f64::cos`.
//! Arguments of magnitude 2²⁰·π/2 (about 1.6·10⁶ rad) and above, and non-finite
//! ones, go to the standard library.
//!
//! The kernel coefficients and the reduction constants are fdlibm's, bit for bit:
//! Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved.
//! Developed at SunPro, a Sun Microsystems, Inc. business.
//! Permission to use, copy, modify, and distribute this software is freely granted,
//! provided that this notice is preserved.

/// First 33 bits of π/2.
const PIO2_1: f64 = f64::from_bits(0x3FF921FB_54400000);
/// π/2 − PIO2_1.
const PIO2_1T: f64 = f64::from_bits(0x3DD0B461_1A626331);
/// Second 33 bits of π/2.
const PIO2_2: f64 = f64::from_bits(0x3DD0B461_1A600000);
/// π/2 − (PIO2_1 + PIO2_2).
const PIO2_2T: f64 = f64::from_bits(0x3BA3198A_2E037073);
/// Third 33 bits of π/2.
const PIO2_3: f64 = f64::from_bits(0x3BA3198A_2E000000);
/// π/2 − (PIO2_1 + PIO2_2 + PIO2_3).
const PIO2_3T: f64 = f64::from_bits(0x397B839A_252049C1);
/// Adding and subtracting 1.5·2⁵² rounds a double below 2⁵¹ to an integer.
const TO_INT: f64 = 1.5 / f64::EPSILON;
/// Arguments at or above this magnitude go to the standard library (the reduction's
/// products n·PIO2_k stay exact for n < 2²⁰).
const MEDIUM: f64 = 1_048_576.0 * core::f64::consts::FRAC_PI_2;

/// `__sin` coefficients.
const S1: f64 = f64::from_bits(0xBFC55555_55555549);
const S2: f64 = f64::from_bits(0x3F811111_1110F8A6);
const S3: f64 = f64::from_bits(0xBF2A01A0_19C161D5);
const S4: f64 = f64::from_bits(0x3EC71DE3_57B1FE7D);
const S5: f64 = f64::from_bits(0xBE5AE5E6_8A2B9CEB);
const S6: f64 = f64::from_bits(0x3DE5D93A_5ACFD57C);

/// `__cos` coefficients.
const C1: f64 = f64::from_bits(0x3FA55555_5555554C);
const C2: f64 = f64::from_bits(0xBF56C16C_16C15177);
const C3: f64 = f64::from_bits(0x3EFA01A0_19CB1590);
const C4: f64 = f64::from_bits(0xBE927E4F_809C52AD);
const C5: f64 = f64::from_bits(0x3E21EE9E_BDB4B1C4);
const C6: f64 = f64::from_bits(0xBDA8FAE9_BE8838D4);

/// `(sin x, cos x)`, both within one unit in the last place.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let ax = x.abs();
    if ax <= core::f64::consts::FRAC_PI_4 {
        // Below 2⁻²⁷ the kernels return x and 1, the correctly rounded results.
        return (kernel_sin(x, 0.0), kernel_cos(x, 0.0));
    }
    if ax >= MEDIUM || ax.is_nan() {
        return x.sin_cos();
    }
    let (n, hi, lo) = reduce(x);
    let (s, c) = (kernel_sin(hi, lo), kernel_cos(hi, lo));
    // sin and cos of (hi + lo) + n·π/2.
    match n & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// x = n·π/2 + (hi + lo) with |hi + lo| ≤ π/4 (slightly more at worst), for
/// π/4 < |x| < MEDIUM: fdlibm's medium-size Cody–Waite reduction, which takes a second
/// and a third part of π/2 when the first cancels too many bits.
#[inline(always)]
fn reduce(x: f64) -> (i32, f64, f64) {
    let f = x * core::f64::consts::FRAC_2_PI + TO_INT - TO_INT;
    let n = f as i32;
    let exponent = |v: f64| ((v.to_bits() >> 52) & 0x7ff) as i32;
    let ex = exponent(x);
    let mut r = x - f * PIO2_1;
    let mut w = f * PIO2_1T;
    let mut hi = r - w;
    if ex - exponent(hi) > 16 {
        // The first part cancelled more than 16 bits: take the second.
        let t = r;
        w = f * PIO2_2;
        r = t - w;
        w = f * PIO2_2T - ((t - r) - w);
        hi = r - w;
        if ex - exponent(hi) > 49 {
            // And the third.
            let t = r;
            w = f * PIO2_3;
            r = t - w;
            w = f * PIO2_3T - ((t - r) - w);
            hi = r - w;
        }
    }
    let lo = (r - hi) - w;
    (n, hi, lo)
}

/// sin(x + y) on [−π/4, π/4], y the tail of x (fdlibm `__sin`).
#[inline(always)]
fn kernel_sin(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    x - ((z * (0.5 * y - v * r) - y) - v * S1)
}

/// cos(x + y) on [−π/4, π/4], y the tail of x (fdlibm `__cos`).
#[inline(always)]
fn kernel_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}
