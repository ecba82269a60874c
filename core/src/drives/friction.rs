//! The friction law of eq. 4.24 (Pedersen and Engja, 2010), used by the screws' threads
//! and the slewing ring: a tanh-smoothed static and Coulomb friction proportional to a
//! normal force, plus viscous friction. Each drive declares its coefficients in its own
//! parameter table (`TS_*` in [`crate::drives::actuator`], `SR_*` in
//! [`crate::drives::slew_drive`]).

/// The friction of eq. 4.24 (Pedersen and Engja, 2010) as a torque per unit of normal
/// force plus a viscous torque: F_f = F_N (μ_s tanh(s v) − ½(μ_s − μ_c) tanh(s(v − 6.5/s))) + μ_v v.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    /// Static coefficient μ_s.
    pub static_coefficient: f64,
    /// Coulomb coefficient μ_c.
    pub coulomb_coefficient: f64,
    /// Viscous coefficient μ_v [N m s/rad].
    pub viscous_coefficient: f64,
    /// Slope s [s/rad].
    pub slope: f64,
}

impl Friction {
    /// The friction of the values `v` = (μ_s, μ_c, μ_v, s), in the order of the
    /// `*_mu_s, *_mu_c, *_mu_v, *_s` rows of a part's parameter table.
    pub const fn from_table(v: &[f64]) -> Friction {
        Friction { static_coefficient: v[0], coulomb_coefficient: v[1], viscous_coefficient: v[2], slope: v[3] }
    }

    /// The factor of F_N in eq. 4.24 at speed `v` [rad/s].
    pub fn normal_force_factor(&self, v: f64) -> f64 {
        let (s, mu_s, mu_c) = (self.slope, self.static_coefficient, self.coulomb_coefficient);
        if mu_s == mu_c {
            // No Stribeck term (tables 6.2, 6.3): the same value as below, whose second
            // term is then a zero (+ 0.0 gives its sign of zero), without its tanh.
            return mu_s * (s * v).tanh() + 0.0;
        }
        mu_s * (s * v).tanh() - 0.5 * (mu_s - mu_c) * (s * (v - 6.5 / s)).tanh()
    }

    /// Friction torque [N m] at normal force `normal_force` \[N\] and speed `v` [rad/s], eq. 4.24.
    pub fn torque(&self, normal_force: f64, v: f64) -> f64 {
        normal_force * self.normal_force_factor(v) + self.viscous_coefficient * v
    }

    /// The odd form of eq. 4.24's factor of F_N: μ_s tanh(s v) − ½(μ_s − μ_c)(tanh(s(v − 6.5/s)) +
    /// tanh(s(v + 6.5/s))): zero at rest, the static peak ≈ μ_s near s v ≈ 4 and the
    /// Coulomb level μ_c beyond s v ≈ 10, in both directions. With μ_s = μ_c (tables
    /// 6.2, 6.3) it is eq. 4.24; otherwise eq. 4.24 as printed gives ½(μ_s − μ_c) at
    /// rest, levels off at ½(μ_s + μ_c) and has no static peak for v < 0.
    pub fn odd_normal_force_factor(&self, v: f64) -> f64 {
        let (s, mu_s, mu_c) = (self.slope, self.static_coefficient, self.coulomb_coefficient);
        let shift = 6.5 / s;
        mu_s * (s * v).tanh() - 0.5 * (mu_s - mu_c) * ((s * (v - shift)).tanh() + (s * (v + shift)).tanh())
    }

    /// Friction torque [N m] of the odd form ([`Friction::odd_normal_force_factor`]) at
    /// normal force `normal_force` \[N\] and speed `v` [rad/s].
    pub fn odd_torque(&self, normal_force: f64, v: f64) -> f64 {
        normal_force * self.odd_normal_force_factor(v) + self.viscous_coefficient * v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With μ_s = μ_c (the screws' table 6.2, the ring's 6.3) the factor is eq. 4.24 as
    /// written, bit for bit (its Stribeck term a zero), at speeds across the law's
    /// range, ±0 included.
    #[test]
    fn without_a_stribeck_term_the_factor_is_eq_4_24_bit_for_bit() {
        for friction in [
            Friction::SCREW_TABLE_6_2,
            Friction::SLEWING_RING_TABLE_6_3,
            Friction { static_coefficient: 0.0, coulomb_coefficient: 0.0, viscous_coefficient: 0.0, slope: 1000.0 },
        ] {
            assert_eq!(friction.static_coefficient, friction.coulomb_coefficient);
            let (s, mu_s, mu_c) = (friction.slope, friction.static_coefficient, friction.coulomb_coefficient);
            let speeds =
                (-400..=400).map(|k| k as f64 * 0.05 / s).chain([0.0, -0.0, 1e-300, -1e-300, 6.5 / s, 1.0, -1.0]);
            for v in speeds {
                let eq_4_24 = mu_s * (s * v).tanh() - 0.5 * (mu_s - mu_c) * (s * (v - 6.5 / s)).tanh();
                assert_eq!(friction.normal_force_factor(v).to_bits(), eq_4_24.to_bits(), "v = {v:e}");
            }
        }
    }
}
