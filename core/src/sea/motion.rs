//! A prescribed base motion: the platform's six coordinates against time from a CSV
//! (columns `time_s`, `surge_m`, `sway_m`, `heave_m`, `roll_deg`, `pitch_deg`, `yaw_deg`),
//! each interpolated by a cubic spline with not-a-knot ends: position, velocity and
//! acceleration continuous, and a motion that is a cubic polynomial in time (a
//! constant velocity or acceleration among them) reproduced exactly, ends included.
//!
//! The spline is written here (the tridiagonal system of the knots' second derivatives,
//! de Boor, A Practical Guide to Splines, ch. IV, the not-a-knot rows folded into the
//! first and last): the maintained interpolation crates either lack the not-a-knot
//! end condition or bring a numerical stack of their own for a 60-line job.

use std::path::Path;

use nalgebra::Vector6;

/// The motion CSV's columns, in the order of the platform's coordinates after time.
pub const COLUMNS: [&str; 7] = ["time_s", "surge_m", "sway_m", "heave_m", "roll_deg", "pitch_deg", "yaw_deg"];

/// A cubic spline with not-a-knot ends through (xᵢ, yᵢ).
#[derive(Debug, Clone, PartialEq)]
pub struct NotAKnotSpline {
    x: Vec<f64>,
    y: Vec<f64>,
    /// The second derivative at each knot.
    m: Vec<f64>,
}

impl NotAKnotSpline {
    /// The spline through `x` (increasing, at least four knots) and `y`.
    ///
    /// # Panics
    ///
    /// If there are fewer than four knots or the lengths differ.
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> NotAKnotSpline {
        let n = x.len() - 1;
        assert!(n >= 3 && y.len() == x.len(), "four knots or more, one value each");
        let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
        let slope = |i: usize| (y[i + 1] - y[i]) / h[i];
        // Rows i = 1..n-1 of h[i-1] M[i-1] + 2(h[i-1] + h[i]) M[i] + h[i] M[i+1] = r[i],
        // with M0 and Mn eliminated by the not-a-knot conditions (the third derivative
        // continuous at x1 and x(n-1)).
        let size = n - 1;
        let (mut sub, mut diag, mut sup, mut rhs) =
            (vec![0.0; size], vec![0.0; size], vec![0.0; size], vec![0.0; size]);
        for r in 0..size {
            let i = r + 1;
            sub[r] = h[i - 1];
            diag[r] = 2.0 * (h[i - 1] + h[i]);
            sup[r] = h[i];
            rhs[r] = 6.0 * (slope(i) - slope(i - 1));
        }
        // M0 = ((h0 + h1) M1 − h0 M2) / h1.
        diag[0] += h[0] * (h[0] + h[1]) / h[1];
        sup[0] -= h[0] * h[0] / h[1];
        // Mn = ((h(n-1) + h(n-2)) M(n-1) − h(n-1) M(n-2)) / h(n-2).
        let (a, b) = (h[n - 2], h[n - 1]);
        diag[size - 1] += b * (a + b) / a;
        sub[size - 1] -= b * b / a;
        let interior = solve_tridiagonal(&sub, &diag, &sup, &rhs);
        let mut m = vec![0.0; n + 1];
        m[1..n].copy_from_slice(&interior);
        m[0] = ((h[0] + h[1]) * m[1] - h[0] * m[2]) / h[1];
        m[n] = ((a + b) * m[n - 1] - b * m[n - 2]) / a;
        NotAKnotSpline { x, y, m }
    }

    /// Value, first and second derivative at `t` (the end polynomials beyond the knots).
    pub fn at(&self, t: f64) -> [f64; 3] {
        let n = self.x.len() - 1;
        let i = self.x.partition_point(|&x| x <= t).clamp(1, n) - 1;
        let (x0, x1) = (self.x[i], self.x[i + 1]);
        let h = x1 - x0;
        let (a, b) = (x1 - t, t - x0);
        let (m0, m1) = (self.m[i], self.m[i + 1]);
        let c0 = self.y[i] / h - m0 * h / 6.0;
        let c1 = self.y[i + 1] / h - m1 * h / 6.0;
        [
            m0 * a.powi(3) / (6.0 * h) + m1 * b.powi(3) / (6.0 * h) + c0 * a + c1 * b,
            -m0 * a * a / (2.0 * h) + m1 * b * b / (2.0 * h) - c0 + c1,
            (m0 * a + m1 * b) / h,
        ]
    }

    /// The last knot.
    pub fn end(&self) -> f64 {
        *self.x.last().expect("knots")
    }
}

/// Thomas's algorithm for a tridiagonal system (`sub[0]` and `sup[last]` unused).
fn solve_tridiagonal(sub: &[f64], diag: &[f64], sup: &[f64], rhs: &[f64]) -> Vec<f64> {
    let n = diag.len();
    let (mut c, mut d) = (vec![0.0; n], vec![0.0; n]);
    c[0] = sup[0] / diag[0];
    d[0] = rhs[0] / diag[0];
    for i in 1..n {
        let w = diag[i] - sub[i] * c[i - 1];
        c[i] = sup[i] / w;
        d[i] = (rhs[i] - sub[i] * d[i - 1]) / w;
    }
    for i in (0..n - 1).rev() {
        d[i] -= c[i] * d[i + 1];
    }
    d
}

/// A base motion the platform follows.
#[derive(Debug, Clone, PartialEq)]
pub struct PrescribedMotion {
    /// Where it was read (for messages and the manifest).
    pub file: String,
    /// One spline per coordinate \[m, rad\].
    pub splines: [NotAKnotSpline; 6],
}

impl PrescribedMotion {
    /// Reads motion CSV `path` (see the module documentation); errors name the file
    /// and line.
    pub fn read(path: &Path) -> Result<PrescribedMotion, (usize, String)> {
        let text = std::fs::read_to_string(path).map_err(|e| (1, format!("cannot read: {e}")))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses motion CSV `text` read from `file`; errors give the line and why.
    pub fn parse(text: &str, file: &str) -> Result<PrescribedMotion, (usize, String)> {
        let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(text.as_bytes());
        let header = reader.headers().map_err(|e| (1, e.to_string()))?.clone();
        let index: Vec<usize> = COLUMNS
            .iter()
            .map(|c| {
                header
                    .iter()
                    .position(|h| h == *c)
                    .ok_or_else(|| (1, format!("no column `{c}`; a motion CSV has the columns {}", COLUMNS.join(", "))))
            })
            .collect::<Result<_, _>>()?;
        let mut columns: [Vec<f64>; 7] = Default::default();
        for (row, record) in reader.records().enumerate() {
            let line = row + 2;
            let record = record.map_err(|e| (line, e.to_string()))?;
            for (c, &i) in index.iter().enumerate() {
                let text = record.get(i).unwrap_or("");
                let v: f64 = text
                    .parse()
                    .ok()
                    .filter(|v: &f64| v.is_finite())
                    .ok_or_else(|| (line, format!("{} = `{text}` is not a finite number", COLUMNS[c])))?;
                columns[c].push(if COLUMNS[c].ends_with("_deg") { v.to_radians() } else { v });
            }
            if let [.., before, now] = columns[0][..] {
                if now <= before {
                    return Err((line, format!("time_s = {now} does not increase (the row before has {before})")));
                }
            }
        }
        if columns[0].len() < 4 {
            return Err((1, format!("{file} has {} rows: a cubic spline needs four at least", columns[0].len())));
        }
        let time = columns[0].clone();
        let splines = std::array::from_fn(|j| NotAKnotSpline::new(time.clone(), columns[j + 1].clone()));
        Ok(PrescribedMotion { file: file.into(), splines })
    }

    /// The first and the last time of the motion \[s\].
    pub fn span(&self) -> [f64; 2] {
        [self.splines[0].x[0], self.splines[0].end()]
    }

    /// η, η̇, η̈ at `t` \[m, rad; per s; per s²\].
    pub fn at(&self, t: f64) -> [Vector6<f64>; 3] {
        let mut out = [Vector6::zeros(); 3];
        for (j, s) in self.splines.iter().enumerate() {
            let v = s.at(t);
            for d in 0..3 {
                out[d][j] = v[d];
            }
        }
        out
    }
}

/// A platform moving as its motion RAOs say in a sea: η(t) = Σᵢ aᵢ Re(H(ωᵢ) e^{i(ωᵢt + εᵢ)})
/// over the sea's components ([`crate::sea::rao::motion_rao`] at each ωᵢ: the steady
/// linear response, no transient), with its rates and accelerations in closed form.
#[derive(Debug, Clone, PartialEq)]
pub struct WaveResponse {
    /// Per component: its frequency \[rad/s\] and the complex amplitude of each of the
    /// six coordinates, the component's amplitude and phase included \[m, rad\].
    pub components: Vec<(f64, [crate::sea::database::Complex64; 6])>,
}

impl WaveResponse {
    /// η, η̇, η̈ at `t`.
    pub fn at(&self, t: f64) -> [Vector6<f64>; 3] {
        let mut out = [Vector6::zeros(); 3];
        for (omega, h) in &self.components {
            let (s, c) = (omega * t).sin_cos();
            for j in 0..6 {
                // Re(h e^{iωt}) and its derivatives.
                let (re, im) = (h[j].re, h[j].im);
                out[0][j] += re * c - im * s;
                out[1][j] += omega * (-re * s - im * c);
                out[2][j] += -omega * omega * (re * c - im * s);
            }
        }
        out
    }
}
