//! `knuckle::kinematics::trig::sin_cos` against the standard library's `sin` and `cos`.

mod common;

use knuckle::kinematics::trig::sin_cos;

/// Distance in units in the last place between two finite doubles.
fn ulps(a: f64, b: f64) -> u64 {
    let key = |v: f64| {
        let bits = v.to_bits() as i64;
        if bits < 0 {
            i64::MIN - bits
        } else {
            bits
        }
    };
    key(a).abs_diff(key(b))
}

/// Largest error against std over `xs`, in ulps of sin and cos.
fn worst(xs: impl Iterator<Item = f64>) -> (u64, u64, usize) {
    let (mut ws, mut wc, mut count) = (0, 0, 0);
    for x in xs {
        let (s, c) = sin_cos(x);
        ws = ws.max(ulps(s, x.sin()));
        wc = wc.max(ulps(c, x.cos()));
        count += 1;
    }
    (ws, wc, count)
}

#[test]
fn within_one_ulp_over_the_joint_range_and_beyond() {
    // Every 1e-4 rad over ±4π covers the range of every coordinate many times over.
    let (s, c, n) = worst((-125_664..=125_664).map(|i| f64::from(i) * 1e-4));
    assert!(n > 250_000);
    assert!(s <= 1 && c <= 1, "sin {s} ulp, cos {c} ulp");
    let mut rng = common::Rng(7);
    let (s, c, _) = worst((0..200_000).map(|_| rng.uniform(-1.6e6, 1.6e6)));
    assert!(s <= 1 && c <= 1, "large arguments: sin {s} ulp, cos {c} ulp");
}

#[test]
fn within_one_ulp_next_to_multiples_of_half_pi() {
    // Where the reduction cancels most: the second and third parts of π/2 are needed.
    let near = (1..2000).flat_map(|k| {
        let x = f64::from(k) * std::f64::consts::FRAC_PI_2;
        let mut v = Vec::new();
        let (mut up, mut down) = (x, x);
        for _ in 0..8 {
            up = f64::from_bits(up.to_bits() + 1);
            down = f64::from_bits(down.to_bits() - 1);
            v.extend([up, down, -up, -down]);
        }
        v
    });
    let (s, c, n) = worst(near);
    assert!(n > 60_000);
    assert!(s <= 1 && c <= 1, "sin {s} ulp, cos {c} ulp");
}

#[test]
fn exact_where_the_answer_is_exact() {
    assert_eq!(sin_cos(0.0), (0.0, 1.0));
    let (s, c) = sin_cos(-0.0);
    assert!(s == 0.0 && s.is_sign_negative() && c == 1.0);
    // Tiny arguments: sin x = x and cos x = 1 to the last bit.
    for x in [1e-300, -3e-20, 2e-9_f64] {
        assert_eq!(sin_cos(x), (x, 1.0), "x = {x:e}");
    }
    // The quarter turns, to the rounding of π/2 itself (std agrees to the bit).
    for k in -8..=8 {
        let x = f64::from(k) * std::f64::consts::FRAC_PI_2;
        let (s, c) = sin_cos(x);
        assert_eq!((s, c), (x.sin(), x.cos()), "k = {k}");
    }
}

#[test]
fn large_and_non_finite_arguments_follow_std() {
    for x in [1.7e6, -3.3e9, 1e300, f64::MAX] {
        assert_eq!(sin_cos(x), x.sin_cos(), "x = {x:e}");
    }
    for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let (s, c) = sin_cos(x);
        assert!(s.is_nan() && c.is_nan(), "x = {x}");
    }
    // sin² + cos² = 1 to rounding across the switch to the library.
    for x in [1.5e6, 1.6e6, 1.65e6] {
        let (s, c) = sin_cos(x);
        assert!((s * s + c * c - 1.0).abs() < 4.0 * f64::EPSILON);
    }
}
