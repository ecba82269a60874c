//! Waves: calm water, a regular wave, or an irregular sea from a JONSWAP spectrum, as a
//! sum of long-crested linear components ζ(t) = Σ aᵢ cos(ωᵢ t + εᵢ) at the platform
//! origin, all travelling at one heading.
//!
//! JONSWAP as in DNV-RP-C205 (2019) §3.5.5: S(ω) = A_γ S_PM(ω) γ^exp(−(ω − ω_p)²/(2σ²ω_p²)),
//! S_PM(ω) = 5/16 H_s² ω_p⁴ ω⁻⁵ exp(−5/4 (ω/ω_p)⁻⁴), A_γ = 1 − 0.287 ln γ, σ = 0.07 below
//! ω_p and 0.09 above. The discretisation: `components` bins of equal width Δω over
//! [0.4 ω_p, 4 ω_p] (that range holds all but a few per mille of the variance for
//! 1 ≤ γ ≤ 7), each component's frequency drawn uniformly inside its bin and its phase
//! uniformly in [0, 2π) (a seeded ChaCha8 generator), its amplitude √(2 S(ωᵢ) Δω).
//! Frequencies at random inside their bins are incommensurate: the sum has no
//! repetition period, where equally spaced ones would repeat after 2π/Δω.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A sea state.
#[derive(Debug, Clone, PartialEq)]
pub enum Waves {
    /// No waves.
    Calm,
    /// A regular wave: height (crest to trough) \[m\], period \[s\], heading \[rad\].
    Regular {
        /// H \[m\].
        height: f64,
        /// T \[s\].
        period: f64,
        /// β: 0 travels along the platform's x (from astern), π/2 along y \[rad\].
        heading: f64,
    },
    /// An irregular sea from a JONSWAP spectrum.
    Jonswap {
        /// H_s \[m\].
        hs: f64,
        /// T_p \[s\].
        tp: f64,
        /// γ ≥ 1.
        gamma: f64,
        /// β \[rad\].
        heading: f64,
        /// The number of components.
        components: usize,
        /// The generator's seed.
        seed: u64,
    },
}

/// One linear wave component: ζᵢ(t) = a cos(ωt + ε).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaveComponent {
    /// Amplitude a \[m\].
    pub amplitude: f64,
    /// Frequency ω \[rad/s\].
    pub omega: f64,
    /// Phase ε \[rad\].
    pub phase: f64,
}

/// The JONSWAP spectrum's lower and upper frequency, in peak frequencies.
pub const JONSWAP_RANGE: [f64; 2] = [0.4, 4.0];

/// The JONSWAP spectral density S(ω) \[m² s\] (DNV-RP-C205 eq. 3.5.5).
pub fn jonswap_density(omega: f64, hs: f64, tp: f64, gamma: f64) -> f64 {
    let wp = 2.0 * std::f64::consts::PI / tp;
    let pm = 5.0 / 16.0 * hs * hs * wp.powi(4) * omega.powi(-5) * (-1.25 * (omega / wp).powi(-4)).exp();
    let sigma = if omega <= wp { 0.07 } else { 0.09 };
    (1.0 - 0.287 * gamma.ln()) * pm * gamma.powf((-(omega - wp).powi(2) / (2.0 * sigma * sigma * wp * wp)).exp())
}

impl Waves {
    /// The heading \[rad\] (0 in calm water).
    pub fn heading(&self) -> f64 {
        match self {
            Waves::Calm => 0.0,
            Waves::Regular { heading, .. } | Waves::Jonswap { heading, .. } => *heading,
        }
    }

    /// Its components.
    pub fn components(&self) -> Vec<WaveComponent> {
        match *self {
            Waves::Calm => Vec::new(),
            Waves::Regular { height, period, .. } => {
                vec![WaveComponent { amplitude: height / 2.0, omega: 2.0 * std::f64::consts::PI / period, phase: 0.0 }]
            }
            Waves::Jonswap { hs, tp, gamma, components, seed, .. } => {
                let wp = 2.0 * std::f64::consts::PI / tp;
                let [lo, hi] = JONSWAP_RANGE.map(|f| f * wp);
                let dw = (hi - lo) / components as f64;
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                (0..components)
                    .map(|i| {
                        let omega = lo + (i as f64 + rng.random::<f64>()) * dw;
                        let phase = 2.0 * std::f64::consts::PI * rng.random::<f64>();
                        let amplitude = (2.0 * jonswap_density(omega, hs, tp, gamma) * dw).sqrt();
                        WaveComponent { amplitude, omega, phase }
                    })
                    .collect()
            }
        }
    }
}

/// The elevation at the platform origin of `components` at time `t` \[m\].
pub fn elevation(components: &[WaveComponent], t: f64) -> f64 {
    components.iter().map(|c| c.amplitude * (c.omega * t + c.phase).cos()).sum()
}
