//! The vector algebra of the derivation on Symbolica atoms: 3-vectors, 3×3 matrices,
//! rotations about an axis, exact rationals, and the trigonometric reductions.

use super::*;

pub(crate) type V3 = [Atom; 3];
pub(crate) type M3 = [[Atom; 3]; 3];

/// Exact rational of the shortest decimal that round-trips `v`.
pub fn rational(v: f64) -> Atom {
    if v == 0.0 {
        return Atom::num(0);
    }
    let text = format!("{:e}", v.abs());
    let (mant, exp) = text.split_once('e').expect("{:e} has an exponent");
    let mut exp: i32 = exp.parse().expect("exponent");
    let digits: String = match mant.split_once('.') {
        Some((a, b)) => {
            exp -= b.len() as i32;
            format!("{a}{b}")
        }
        None => mant.to_string(),
    };
    let num: i128 = digits.parse().expect("digits");
    let mut out = Atom::num(if v < 0.0 { -num } else { num });
    while exp != 0 {
        let step = exp.clamp(-30, 30);
        out = if step > 0 {
            out * Atom::num(10i128.pow(step as u32))
        } else {
            out * Atom::num((1, 10i128.pow((-step) as u32)))
        };
        exp -= step;
    }
    out
}

pub(crate) fn zero() -> Atom {
    Atom::num(0)
}

pub(crate) fn dot(a: &V3, b: &V3) -> Atom {
    &a[0] * &b[0] + &a[1] * &b[1] + &a[2] * &b[2]
}

pub(crate) fn cross(a: &V3, b: &V3) -> V3 {
    [&a[1] * &b[2] - &a[2] * &b[1], &a[2] * &b[0] - &a[0] * &b[2], &a[0] * &b[1] - &a[1] * &b[0]]
}

pub(crate) fn mat_vec(m: &M3, v: &V3) -> V3 {
    std::array::from_fn(|i| &m[i][0] * &v[0] + &m[i][1] * &v[1] + &m[i][2] * &v[2])
}

pub(crate) fn mat_t_vec(m: &M3, v: &V3) -> V3 {
    std::array::from_fn(|i| &m[0][i] * &v[0] + &m[1][i] * &v[1] + &m[2][i] * &v[2])
}

pub(crate) fn mat_mul(a: &M3, b: &M3) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| &a[i][0] * &b[0][j] + &a[i][1] * &b[1][j] + &a[i][2] * &b[2][j]))
}

pub(crate) fn add(a: &V3, b: &V3) -> V3 {
    std::array::from_fn(|i| &a[i] + &b[i])
}

pub(crate) fn unit(axis: usize) -> V3 {
    std::array::from_fn(|i| Atom::num(i64::from(i == axis)))
}

pub(crate) fn identity() -> M3 {
    std::array::from_fn(unit)
}

/// Rotation about a principal axis with the given cosine and sine (eq. 4.7).
pub(crate) fn axis_rotation(axis: Axis, c: &Atom, s: &Atom) -> M3 {
    let (o, z) = (Atom::num(1), zero());
    match axis {
        Axis::X => [[o, z.clone(), z.clone()], [z.clone(), c.clone(), -s], [z, s.clone(), c.clone()]],
        Axis::Y => [[c.clone(), z.clone(), s.clone()], [z.clone(), o, z.clone()], [-s, z, c.clone()]],
        Axis::Z => [[c.clone(), -s, z.clone()], [s.clone(), c.clone(), z.clone()], [z.clone(), z, o]],
    }
}

/// Reduces an expanded `g` with s² = 1 − c² for every (s, c) pair.
pub(crate) fn reduce_pairs(g: &Atom, pairs: &[(&Atom, &Atom)]) -> Atom {
    let mut g = g.clone();
    for &(s, c) in pairs {
        if !has_power_ge2(&g, s) {
            continue;
        }
        let one_minus_c2 = Atom::num(1) - c.pow(Atom::num(2));
        let mut acc = zero();
        for (key, coeff) in g.coefficient_list::<u16>(std::slice::from_ref(s)) {
            let e = (0..64u16).find(|&e| key == s.pow(Atom::num(i64::from(e)))).expect("key is a power of s");
            let term = coeff * s.pow(Atom::num(i64::from(e % 2))) * one_minus_c2.pow(Atom::num(i64::from(e / 2)));
            acc += term;
        }
        g = acc.expand();
    }
    g
}

pub(crate) fn has_power_ge2(g: &Atom, s: &Atom) -> bool {
    g.coefficient_list::<u16>(std::slice::from_ref(s)).iter().any(|(k, _)| !(k.is_one() || k == s))
}
