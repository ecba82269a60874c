//! Event location and breakpoints of both integrators on a system whose exact solution
//! is known: a thermostat, ẋ = +1 while heating and −1 while cooling, switching at
//! x = 1 and x = 0 (a triangle wave of period 2), with a time breakpoint at which the
//! rate doubles and a shadow switch that trips at the same instants as the main one.

use nalgebra::SVector;

use knuckle::sim::integrator::{Fixed, Hybrid, Rk4, System};
use knuckle::sim::solver::{integrate_hybrid, HybridSolver, Method, Tolerances};

#[derive(Default)]
struct Thermostat {
    cooling: bool,
    shadow: bool,
    switches: Vec<f64>,
    shadow_switches: Vec<f64>,
    segment_start: f64,
    /// Right-hand sides evaluated (the oracle of the solver's statistics).
    evaluations: u64,
}

impl Thermostat {
    /// The rate doubles from t = 3 s: a time breakpoint.
    fn speed(&self) -> f64 {
        if self.segment_start >= 3.0 {
            2.0
        } else {
            1.0
        }
    }
}

#[derive(Debug, thiserror::Error)]
#[error("never")]
struct Never;

impl System<1> for Thermostat {
    type Error = Never;
    fn derivative(&mut self, _t: f64, _x: &SVector<f64, 1>) -> Result<SVector<f64, 1>, Never> {
        self.evaluations += 1;
        Ok(SVector::from([if self.cooling { -self.speed() } else { self.speed() }]))
    }
}

impl Hybrid<1> for Thermostat {
    const EVENTS: usize = 3;
    fn begin_segment(&mut self, t: f64, _x: &SVector<f64, 1>) -> Result<(), Never> {
        self.segment_start = t;
        Ok(())
    }
    fn events(&mut self, _t: f64, x: &SVector<f64, 1>, out: &mut [f64]) -> Result<(), Never> {
        let g = |cooling: bool| if cooling { x[0] } else { 1.0 - x[0] };
        out[0] = g(self.cooling);
        out[1] = g(self.shadow);
        out[2] = 1.0; // never fires
        Ok(())
    }
    fn handle_event(&mut self, index: usize, t: f64, _x: &SVector<f64, 1>) {
        match index {
            0 => {
                self.cooling = !self.cooling;
                self.switches.push(t);
            }
            1 => {
                self.shadow = !self.shadow;
                self.shadow_switches.push(t);
            }
            _ => panic!("event 2 never changes sign"),
        }
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        (t < 3.0).then_some(3.0)
    }
}

/// x(t): triangle wave of period 2 up to t = 3 (x(3) = 1, cooling starts), then of period 1.
fn exact(t: f64) -> f64 {
    if t <= 3.0 {
        let phase = t % 2.0;
        if phase <= 1.0 {
            phase
        } else {
            2.0 - phase
        }
    } else {
        let phase = (2.0 * (t - 3.0)) % 2.0;
        if phase <= 1.0 {
            1.0 - phase
        } else {
            phase - 1.0
        }
    }
}

#[test]
fn both_integrators_locate_the_switches_and_stop_on_the_breakpoint() {
    let t_end = 5.3;
    let mut adaptive = Thermostat::default();
    let mut worst: f64 = 0.0;
    let (t, x) = integrate_hybrid(
        &mut adaptive,
        0.0,
        SVector::from([0.0]),
        t_end,
        Tolerances { relative: 1e-8, absolute: 1e-10, ..Default::default() },
        |_, t, x| {
            worst = worst.max((x[0] - exact(t)).abs());
            true
        },
    )
    .unwrap();
    assert_eq!(t, t_end);
    assert!(
        worst < 1e-6 && (x[0] - exact(t_end)).abs() < 1e-6,
        "worst {worst}, x({t}) = {}, switches {:?} {:?}",
        x[0],
        adaptive.switches,
        adaptive.shadow_switches
    );
    // Switches at 1, 2, 3 (the breakpoint coincides with x = 1), 3.5, 4, 4.5, 5; the
    // shadow switch at the same instants.
    let want = [1.0, 2.0, 3.0, 3.5, 4.0, 4.5, 5.0];
    for switches in [&adaptive.switches, &adaptive.shadow_switches] {
        assert_eq!(switches.len(), want.len(), "{switches:?}");
        assert!(switches.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-6), "{switches:?}");
    }

    let mut fixed = Thermostat::default();
    let (t, x) =
        Rk4 { step: 0.013 }.integrate_hybrid(&mut fixed, 0.0, SVector::from([0.0]), t_end, |_, _, _| true).unwrap();
    assert!((t - t_end).abs() < 1e-12 && (x[0] - exact(t_end)).abs() < 1e-9, "x({t}) = {}", x[0]);
    for switches in [&fixed.switches, &fixed.shadow_switches] {
        assert_eq!(switches.len(), want.len(), "{switches:?}");
        assert!(switches.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-9), "{switches:?}");
    }
}

/// ẋ = x², x(0) = 1: x = 1/(1 − t) blows up at t = 1.
struct BlowUp;

impl System<1> for BlowUp {
    type Error = Never;
    fn derivative(&mut self, _t: f64, x: &SVector<f64, 1>) -> Result<SVector<f64, 1>, Never> {
        Ok(SVector::from([x[0] * x[0]]))
    }
}

#[test]
fn a_diverging_run_stops_with_an_error_naming_the_time() {
    let err = knuckle::sim::solver::integrate_adaptive(
        &mut BlowUp,
        0.0,
        SVector::from([1.0]),
        2.0,
        Tolerances::default(),
        |_, _| true,
    )
    .unwrap_err()
    .to_string();
    // Either the state turns non-finite or the step size collapses: both before t = 1.
    let t: f64 = err
        .split("t = ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no time in `{err}`"));
    assert!((0.99..=1.0).contains(&t), "{err}");
    let err = Rk4 { step: 1e-3 }.integrate(&mut BlowUp, 0.0, SVector::from([1.0]), 2.0, |_, _| {}).unwrap_err();
    assert!(
        matches!(err, knuckle::sim::integrator::IntegrationError::Diverged { t, .. } if (0.99..=1.01).contains(&t)),
        "{err}"
    );
}

/// The solver's statistics add up over the segments of a run with events and a
/// breakpoint, on both methods: the right-hand sides it counts are those the system
/// saw, one segment starts at the start and at each of the seven switches (and one
/// more where the switch at 3 s is located a hair before the breakpoint there, as
/// ESDIRK34 locates it), and every step makes at least one Newton iteration per
/// implicit stage (BDF one, ESDIRK34 three), which the last segment's counts alone
/// would not reach.
#[test]
fn solver_statistics_add_up_over_the_segments() {
    for (method, stages) in [(Method::Bdf, 1), (Method::Esdirk34, 3)] {
        let mut thermostat = Thermostat::default();
        let tolerances = Tolerances { relative: 1e-8, absolute: 1e-10, method, ..Default::default() };
        let mut solver = HybridSolver::new(Fixed::<Thermostat, 1>(&mut thermostat), 0.0, vec![0.0], tolerances);
        solver.advance_to(5.3, |_, _, _| true).unwrap();
        let stats = solver.statistics();
        assert_eq!(solver.method(), method);
        assert_eq!(stats.steps, solver.steps());
        drop(solver);
        assert_eq!(thermostat.switches.len(), 7, "{method:?}: {:?}", thermostat.switches);
        assert_eq!(stats.right_hand_sides, thermostat.evaluations, "{method:?}: {stats:?}");
        assert!((1 + 7..=1 + 7 + 1).contains(&stats.segments), "{method:?}: {stats:?}");
        assert!(stats.newton_iterations >= stages * stats.steps, "{method:?}: {stats:?}");
        assert!(stats.factorizations >= stats.segments, "{method:?}: {stats:?}");
        assert!(
            stats.jacobian_evaluations > 0 && stats.jacobian_evaluations < stats.right_hand_sides,
            "{method:?}: {stats:?}"
        );
        let line = stats.to_string();
        assert!(line.starts_with(&format!("{} steps (", stats.steps)), "{line}");
    }
}
