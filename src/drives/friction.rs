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
