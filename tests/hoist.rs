//! The hoisting system's parts (wire, winch and reel, brake, winch and brake
//! controller) against independent oracles: table 5.29's reel, a numeric annulus,
//! closed-form statics, finite differences of the wire's energy, the pendulum and
//! spring-mass frequencies, free fall, and energy conservation of the wire hanging from
//! a fixed tip (the crane held).

use nalgebra::{SVector, Vector3};

use knuckle::control::speed::PidState;
use knuckle::control::winch::{corrected_winch_set_point, BrakeController, BRAKE_CONTROLLER_DEFAULTS, MIN_WIRE_LENGTH};
use knuckle::drives::brake::Brake;
use knuckle::drives::winch::{Winch, WinchInputs, WINCH_DEFAULTS};
use knuckle::mechanics::wire::{self, Wire, WireInputs, DAMPER_ENGAGEMENT};
use knuckle::sim::integrator::{Rk4, System};
use knuckle::sim::parts::{defaults, Part};
use knuckle::sim::solver::{integrate_adaptive, Tolerances};

const G: f64 = 9.81;
const LOAD: f64 = 16.0;

/// E.1's wire.
fn e1_wire() -> Wire {
    Wire::from_table(&defaults::<6>(wire::PARAMETERS)).unwrap()
}

/// E.1's winch winding E.1's wire.
fn e1_winch() -> Winch {
    let w = e1_wire();
    Winch::from_table(&WINCH_DEFAULTS, w.diameter, w.mass_per_length())
}

#[test]
fn reel_diameter_follows_table_5_29() {
    let winch = e1_winch();
    assert_eq!(winch.reel_diameter(0.0), 0.04, "empty: Dr0");
    // Table 5.29: 191 m of 2 mm wire fill the reel to 100 mm.
    let full = winch.reel_diameter(191.0);
    assert!((full - 0.100).abs() <= 0.0003, "D(191 m) = {full} m");
    // Eq. 4.28 inverted gives the length back.
    let stored = winch.reel.stored_at_diameter(full, winch.wire_diameter);
    assert!((stored - 191.0).abs() <= 1e-9);
}

#[test]
fn stored_wire_inertia_is_that_of_an_annulus() {
    let winch = e1_winch();
    let stored = 150.0;
    let (r0, r1) = (0.02, winch.reel_diameter(stored) / 2.0);
    let mass = winch.wire_mass_per_length * stored;
    // ∫ r² dm over the annulus, dm = m 2πr dr / (π (r1² − r0²)), by Simpson's rule.
    let n = 2000;
    let h = (r1 - r0) / n as f64;
    let f = |r: f64| r * r * mass * 2.0 * r / (r1 * r1 - r0 * r0);
    let mut integral = f(r0) + f(r1);
    for i in 1..n {
        integral += if i % 2 == 1 { 4.0 } else { 2.0 } * f(r0 + i as f64 * h);
    }
    integral *= h / 3.0;
    let inertia = winch.reel.stored_wire_inertia(stored, winch.wire_diameter, winch.wire_mass_per_length);
    assert!((inertia - integral).abs() <= 1e-9 * integral, "{inertia} vs {integral}");
    // E.1's wire: 22.6 g/m, so 3.39 kg on the reel, about 4.15e-3 kg m².
    assert!((winch.wire_mass_per_length - 0.022619).abs() < 1e-6);
    assert!((inertia - 4.15e-3).abs() < 0.01e-3, "{inertia}");
}

/// The winch alone, its reel pulled by a constant tension, the motor at a constant
/// voltage, no brake.
struct WinchAtVoltage {
    winch: Winch,
    voltage: f64,
    tension: f64,
}

impl System<4> for WinchAtVoltage {
    type Error = std::convert::Infallible;
    fn derivative(&mut self, _t: f64, x: &SVector<f64, 4>) -> Result<SVector<f64, 4>, Self::Error> {
        let mut rates = SVector::<f64, 4>::zeros();
        let inputs =
            WinchInputs { voltage: self.voltage, open_circuit: false, line_pull: self.tension, brake_torque: 0.0 };
        self.winch.evaluate(&inputs, x.as_slice(), rates.as_mut_slice());
        Ok(rates)
    }
}

#[test]
fn winch_hoists_16_kg_at_the_line_speed_of_its_constants() {
    let winch = e1_winch();
    let tension = LOAD * G;
    let mut sys = WinchAtVoltage { winch, voltage: -24.0, tension };
    // From rest, 150 m on the reel, 1 m paid out; hauling in at full voltage for 2 s.
    let x0 = SVector::<f64, 4>::from([0.0, 0.0, 150.0, 1.0]);
    let x = Rk4 { step: 1e-5 }.integrate(&mut sys, 0.0, x0, 2.0, |_, _| {}).unwrap();
    let line_speed = winch.line_speed(x[1], x[2]);
    // The closed form from the data sheet values (E.1): steady current from the torque
    // balance at the reel, speed from the armature's voltage balance.
    let stored = x[2];
    let d = (stored * 0.002f64.powi(2) / (0.13 * 0.7) + 0.04f64.powi(2)).sqrt();
    let (n, eta, kt, r) = (43.0 * 2.0, 0.75 * 0.9, 0.0534, 0.307);
    let ke = 60.0 / (2.0 * std::f64::consts::PI * 179.0);
    let current = -tension * d / 2.0 / (eta * n * kt);
    let motor_speed = (-24.0 - r * current) / ke;
    let want = motor_speed / n * d / 2.0;
    assert!((line_speed - want).abs() <= 1e-4 * want.abs(), "{line_speed} vs {want} m/s");
    assert!((line_speed - winch.steady_line_speed(-24.0, tension, stored)).abs() <= 1e-4 * want.abs());
    // About 0.23 m/s hauling in (docs/physics.md's derivation), current about 2.3 A.
    assert!((line_speed + 0.230).abs() <= 0.03 * 0.230, "{line_speed} m/s");
    assert!((x[0] - current).abs() <= 1e-3 * current.abs() && (current + 2.29).abs() < 0.05, "{} A", x[0]);
    // What left the reel arrived in the wire.
    assert!((x[2] + x[3] - 151.0).abs() <= 1e-9, "{} + {}", x[2], x[3]);
}

#[test]
fn brake_is_odd_holds_40_nm_and_slides_at_its_coulomb_level() {
    let brake = Brake::TABLE_5_33;
    for w in [1e-5, 1e-3, 3e-3, 0.01, 0.5, 10.0] {
        let (a, b) = (brake.torque(1.0, w), brake.torque(1.0, -w));
        assert!((a + b).abs() <= 1e-12 * a.abs(), "odd at {w}: {a} {b}");
        assert!(a > 0.0, "opposes motion at {w}");
    }
    assert_eq!(brake.torque(1.0, 0.0), 0.0);
    // Eq. 5.12: μ_b F_pads r_disc = 0.1·5000 N·0.08 m = 40 N m.
    let hold = brake.holding_torque();
    assert!((hold - 40.0).abs() <= 0.01 * 40.0, "holding {hold} N m");
    // Sliding: μ_c F_N = 30 N m (plus μ_v ω).
    let sliding = brake.torque(1.0, 1.0);
    assert!((sliding - (0.006 * 5000.0 + 0.0002)).abs() <= 1e-9, "{sliding}");
    // The signal scales it; released, nothing; clamped to [0, 1].
    assert!((brake.torque(0.5, 1.0) - 0.5 * sliding).abs() <= 1e-12);
    assert_eq!(brake.torque(0.0, 1.0), 0.0);
    assert_eq!(brake.torque(2.0, 1.0), sliding);
    assert_eq!(brake.torque(-1.0, 1.0), 0.0);
}

#[test]
fn brake_controller_brakes_only_to_slow_down() {
    let c = BrakeController::from_table(&BRAKE_CONTROLLER_DEFAULTS);
    let rest = PidState::default();
    // Asked to stop while turning: condition |0.5| − |0| > 0, the brake comes on.
    let stop = c.evaluate(0.5, 0.0, &rest);
    assert_eq!(stop.condition, 0.5);
    assert_eq!(stop.signal, 1.0, "80·0.5 + 80·0.5·1, limited to 1");
    // Accelerating (asked faster than it turns): no brake.
    let go = c.evaluate(0.2, -0.8, &rest);
    assert_eq!(go.signal, 0.0);
    // The derivative state integrates the brake's own uD_B = K_B e N_B − uDstate_B.
    let state = PidState { integral: 0.0, derivative_state: 0.3 };
    let out = c.evaluate(0.005, 0.0, &state);
    let ud_b = 80.0 * 0.005 * 1.0 - 0.3;
    assert!((out.rates.derivative_state - ud_b * 1.0 / 1.0).abs() <= 1e-12);
    assert!((out.signal - (80.0 * 0.005 + ud_b)).abs() <= 1e-12, "{}", out.signal);
    assert!((out.rates.integral - 80.0 * 0.005 / 0.01).abs() <= 1e-9);
}

#[test]
fn winch_set_point_keeps_the_wire_and_the_reel() {
    // Short wire: only paying out (positive) passes.
    assert_eq!(corrected_winch_set_point(-0.7, MIN_WIRE_LENGTH, 0.09, 0.04), 0.0);
    assert_eq!(corrected_winch_set_point(0.7, 0.05, 0.09, 0.04), 0.7);
    // Empty reel: only hauling in.
    assert_eq!(corrected_winch_set_point(0.7, 2.0, 0.04, 0.04), 0.0);
    assert_eq!(corrected_winch_set_point(-0.7, 2.0, 0.04, 0.04), -0.7);
    assert_eq!(corrected_winch_set_point(0.3, 2.0, 0.09, 0.04), 0.3);
}

#[test]
fn wire_parameters_are_checked() {
    let mut v = defaults::<6>(wire::PARAMETERS);
    for bad in [0.0, 2.5, -1.0, f64::NAN, 1e6] {
        v[wire::param::NWE] = bad;
        let e = Wire::from_table(&v).unwrap_err();
        assert!(e.contains("NWE"), "{e}");
    }
    v[wire::param::NWE] = 1.0;
    assert_eq!(Wire::from_table(&v).unwrap().elements, 1);
    // The model checks it whether or not the load hangs on the wire.
    let mut model = knuckle::sim::CraneModel::thesis("long", LOAD).unwrap();
    let e = model.set("NWE", 2.5).unwrap_err().to_string();
    assert!(e.contains("NWE") && e.contains("whole number"), "{e}");
    model.set("NWE", 3.0).unwrap();
    assert_eq!(model.with_wire().unwrap().hoist.unwrap().wire.elements, 3);
}

fn inputs(paid_out: f64) -> WireInputs {
    WireInputs {
        tip: Vector3::new(0.3, -0.2, 4.0),
        tip_velocity: Vector3::zeros(),
        paid_out,
        payout_rate: 0.0,
        load: LOAD,
        gravity: G,
    }
}

#[test]
fn hanging_wire_is_in_equilibrium_with_the_weight_at_the_tip() {
    for n in [1usize, 5, 12] {
        let w = Wire { elements: n, ..e1_wire() };
        let i = inputs(1.0);
        let mut x = vec![0.0; w.state_len()];
        w.hanging_state(&i.tip, 1.0, LOAD, G, &Vector3::zeros(), &mut x);
        let mut rates = vec![0.0; w.state_len()];
        let out = w.evaluate(&i, &x, &mut rates);
        // At rest to rounding: a position rounded by 1e-15 m on an element of
        // k = 7.5e6 N/m (n = 12) moves its 1.9 g node by about 1e-5 m/s².
        let max_a = rates[3 * n..].iter().fold(0.0f64, |m, a| m.max(a.abs()));
        assert!(max_a <= 1e-5, "n = {n}: accelerations up to {max_a} m/s^2");
        // Tension at the tip: (m0 + wire mass) g, straight down.
        let weight = (LOAD + 7200.0 * std::f64::consts::PI * 1e-6 * 1.0) * G;
        assert!((out.top.tension - weight).abs() <= 1e-9 * weight, "n = {n}: {} vs {weight}", out.top.tension);
        assert!((out.tip_force - Vector3::new(0.0, 0.0, -weight)).norm() <= 1e-9 * weight);
        assert!(!out.slack);
        // Total stretch, closed form: Σ_j g (m0 + (N − j) m_e) / k with m_e = ρ A L/N.
        let (ea, me) = (2e11 * std::f64::consts::PI * 1e-6, 7200.0 * std::f64::consts::PI * 1e-6 / n as f64);
        let k = ea * n as f64;
        let want: f64 = (0..n).map(|j| G * (LOAD + (n - j) as f64 * me) / k).sum();
        let got = i.tip.z - x[3 * (n - 1) + 2] - 1.0;
        assert!((got - want).abs() <= 1e-9 * want + 1e-15, "n = {n}: stretch {got} vs {want}");
        assert!((w.hanging_stretch(1.0, LOAD, G) - want).abs() <= 1e-12 * want);
        // 16 kg on 1 m of E.1's wire: 0.25 mm.
        assert!((want - 0.25e-3).abs() < 0.005e-3, "{want}");
    }
}

#[test]
fn wire_forces_are_the_gradient_of_its_potential_energy() {
    let w = Wire { damping: 0.0, ..e1_wire() };
    let n = w.elements;
    let i = inputs(1.0);
    let mut x = vec![0.0; w.state_len()];
    w.hanging_state(&i.tip, 1.0, LOAD, G, &Vector3::new(0.05, -0.03, -0.0002), &mut x);
    // Move the nodes off the line, keeping every element taut.
    for j in 0..n {
        x[3 * j] += 1e-3 * (j as f64 * 1.7).sin();
        x[3 * j + 1] += 1e-3 * (j as f64 * 0.9).cos();
    }
    let mut rates = vec![0.0; w.state_len()];
    w.evaluate(&i, &x, &mut rates);
    let potential = |x: &[f64]| {
        let (_, g, e) = w.energy(&i, x);
        g + e
    };
    for j in 0..n {
        let m = w.node_mass(j, 1.0, LOAD);
        for c in 0..3 {
            let h = 1e-7;
            let (mut a, mut b) = (x.clone(), x.clone());
            a[3 * j + c] += h;
            b[3 * j + c] -= h;
            let force = -(potential(&a) - potential(&b)) / (2.0 * h);
            let got = m * rates[3 * n + 3 * j + c];
            assert!((got - force).abs() <= 1e-5 * force.abs().max(1.0), "node {j} axis {c}: {got} vs {force}");
        }
    }
}

#[test]
fn a_wire_cannot_push_and_goes_taut_without_a_spike() {
    let w = e1_wire();
    let k = w.element_stiffness(1.0);
    let d = w.element_damping();
    assert_eq!(d, 50.0, "5 elements of 5·sigma N s/m");
    // Slack carries nothing, however fast it closes or opens.
    assert_eq!(w.tension(-1e-3, 5.0, 1.0), 0.0);
    assert_eq!(w.tension(0.0, 5.0, 1.0), 0.0);
    // Continuous at taut-again: the damper's force comes in with the stretch.
    let just = w.tension(1e-12, 5.0, 1.0);
    assert!(just <= k * 1e-12 + d * 5.0 * 1e-6 + 1e-12, "{just} N just taut");
    let full = w.tension(2.0 * DAMPER_ENGAGEMENT, 5.0, 1.0);
    assert!((full - (k * 2.0 * DAMPER_ENGAGEMENT + d * 5.0)).abs() <= 1e-9 * full);
    // The damper never makes it push.
    assert_eq!(w.tension(1e-5, -1e4, 1.0), 0.0);
    // A node above its element's top: slack, flagged, no force on the tip.
    let i = inputs(1.0);
    let mut x = vec![0.0; w.state_len()];
    w.hanging_state(&i.tip, 1.0, LOAD, G, &Vector3::new(0.0, 0.0, 0.05), &mut x);
    let mut rates = vec![0.0; w.state_len()];
    let out = w.evaluate(&i, &x, &mut rates);
    assert!(out.slack && out.top.tension == 0.0 && out.tip_force == Vector3::zeros());
    for j in 0..w.elements {
        assert!((rates[3 * w.elements + 3 * j + 2] + G).abs() <= 1e-12, "node {j} falls freely");
    }
}

/// The wire hanging from a fixed tip, its length fixed (the crane and the winch held).
struct FixedTip {
    wire: Wire,
    inputs: WireInputs,
}

const N5: usize = 5;
const D5: usize = 6 * N5;

impl System<D5> for FixedTip {
    type Error = std::convert::Infallible;
    fn derivative(&mut self, _t: f64, x: &SVector<f64, D5>) -> Result<SVector<f64, D5>, Self::Error> {
        let mut rates = SVector::<f64, D5>::zeros();
        self.wire.evaluate(&self.inputs, x.as_slice(), rates.as_mut_slice());
        Ok(rates)
    }
}

fn fixed_tip(damping: f64, offset: Vector3<f64>) -> (FixedTip, SVector<f64, D5>) {
    let wire = Wire { damping, ..e1_wire() };
    assert_eq!(wire.elements, N5);
    let inputs = inputs(1.0);
    let mut x = SVector::<f64, D5>::zeros();
    wire.hanging_state(&inputs.tip, 1.0, LOAD, G, &offset, x.as_mut_slice());
    (FixedTip { wire, inputs }, x)
}

fn load(x: &SVector<f64, D5>) -> Vector3<f64> {
    Vector3::new(x[3 * N5 - 3], x[3 * N5 - 2], x[3 * N5 - 1])
}

/// Times at which `signal` crosses its mean upwards, by linear interpolation.
fn upward_crossings(samples: &[(f64, f64)]) -> Vec<f64> {
    let mean = samples.iter().map(|s| s.1).sum::<f64>() / samples.len() as f64;
    samples
        .windows(2)
        .filter(|w| w[0].1 < mean && w[1].1 >= mean)
        .map(|w| w[0].0 + (mean - w[0].1) / (w[1].1 - w[0].1) * (w[1].0 - w[0].0))
        .collect()
}

fn period(samples: &[(f64, f64)]) -> f64 {
    let c = upward_crossings(samples);
    assert!(c.len() >= 3, "{} crossings", c.len());
    (c[c.len() - 1] - c[0]) / (c.len() - 1) as f64
}

#[test]
fn released_load_swings_with_the_pendulum_period() {
    let (mut sys, x0) = fixed_tip(10.0, Vector3::new(0.1, 0.0, 0.0));
    let tip = sys.inputs.tip;
    let mut xs = Vec::new();
    let mut lengths = Vec::new();
    let tol = Tolerances { relative: 1e-8, absolute: 1e-10, ..Default::default() };
    integrate_adaptive(&mut sys, 0.0, x0, 6.0, tol, |t, x| {
        xs.push((t, load(x).x - tip.x));
        lengths.push((load(x) - tip).norm());
        true
    })
    .unwrap();
    let ell = lengths.iter().sum::<f64>() / lengths.len() as f64;
    let want = 2.0 * std::f64::consts::PI * (ell / G).sqrt();
    let got = period(&xs);
    assert!((got - want).abs() <= 0.01 * want, "period {got} s vs 2π√(ℓ/g) = {want} s");
}

#[test]
fn load_bounces_at_the_wires_spring_mass_frequency() {
    let (mut sys, x0) = fixed_tip(10.0, Vector3::new(0.0, 0.0, -0.2e-3));
    let mut zs = Vec::new();
    let tol = Tolerances { relative: 1e-9, absolute: 1e-12, ..Default::default() };
    integrate_adaptive(&mut sys, 0.0, x0, 0.3, tol, |t, x| {
        zs.push((t, load(x).z));
        true
    })
    .unwrap();
    let got = 1.0 / period(&zs);
    let want = (2e11 * std::f64::consts::PI * 1e-6 / (1.0 * LOAD)).sqrt() / (2.0 * std::f64::consts::PI);
    assert!((got - want).abs() <= 0.03 * want, "bounce {got} Hz vs √(EA/(L m0))/2π = {want} Hz");
}

#[test]
fn load_released_above_its_rest_falls_freely_until_the_wire_catches_it() {
    let (mut sys, x0) = fixed_tip(10.0, Vector3::new(0.0, 0.0, 0.05));
    let wire = sys.wire;
    // Free fall: the load's speed is g t. Caught: it leaves g t by 1 % (the light nodes
    // above snap taut one by one before, and tug at it a little).
    let mut caught = None;
    let mut rebound = false;
    let tol = Tolerances { relative: 1e-8, absolute: 1e-10, ..Default::default() };
    integrate_adaptive(&mut sys, 0.0, x0, 0.3, tol, |t, x| {
        let v = wire.velocity(x.as_slice(), N5 - 1).z;
        if caught.is_none() && (v + G * t).abs() > 0.01 * G * t {
            caught = Some(t);
        }
        rebound |= caught.is_some() && v > 0.0;
        !rebound
    })
    .unwrap();
    let want = (2.0 * 0.05 / G).sqrt();
    let got = caught.expect("the wire catches the load");
    assert!((got - want).abs() <= 0.01 * want, "free fall {got} s vs √(2·0.05/g) = {want} s");
    assert!(rebound, "the wire stops the load and throws it back up");
}

#[test]
fn swinging_load_conserves_energy_without_damping() {
    let (mut sys, x0) = fixed_tip(0.0, Vector3::new(0.1, 0.05, 0.0));
    let (wire, inputs) = (sys.wire, sys.inputs);
    let energy = |x: &SVector<f64, D5>| {
        let (k, g, e) = wire.energy(&inputs, x.as_slice());
        k + g + e
    };
    let e0 = energy(&x0);
    // The scale: the swing's energy, m0 g ℓ (1 − cos θ) with θ ≈ 0.1 rad.
    let swing = LOAD * G * 1.0 * (1.0 - (0.1f64).cos());
    let mut worst = 0.0f64;
    let tol = Tolerances { relative: 1e-10, absolute: 1e-12, ..Default::default() };
    integrate_adaptive(&mut sys, 0.0, x0, 5.0, tol, |_, x| {
        worst = worst.max((energy(x) - e0).abs());
        true
    })
    .unwrap();
    assert!(worst <= 1e-6 * e0.abs(), "energy drift {worst} J of {e0} J");
    assert!(worst <= 1e-3 * swing, "energy drift {worst} J against the swing's {swing} J");
}

// --- The hoist on the crane ---------------------------------------------------------

use knuckle::sim::hoist::{HoistCommand, HoistStart};
use knuckle::sim::{CraneModel, MotorCommand, Simulation};

/// The long crane of fig. 5.53's pose with 16 kg on `wire_length` of wire, 150 m on the
/// reel, the load displaced by `offset`, every motor and the winch held.
fn hoisted(wire_length: f64, offset: Vector3<f64>) -> Simulation {
    let model = CraneModel::thesis("long", LOAD).unwrap().with_wire().unwrap();
    let start = HoistStart { wire_length, wire_on_reel: 150.0, offset };
    let q0 = Vector3::new(0.0, 86.7f64.to_radians(), -30.6f64.to_radians());
    Simulation::hoisted(model, [0.0; 3].map(MotorCommand::constant), HoistCommand::hold(), q0, &start).unwrap()
}

/// The wire runs hold the positions and angles to 1e-6 and the other states to 1e-5
/// (`HOIST_TOLERANCES`): the positions are, by name, the three joint angles, the
/// wire's two amounts and the nodes' 3·NWE coordinates, whatever NWE; and the solver
/// uses them: the same 2 s of swing take fewer steps than at 1e-6 on every state
/// (the run against which the tolerance was chosen, docs/physics.md).
#[test]
fn wire_runs_hold_positions_and_rates_to_their_own_absolute_tolerances() {
    use knuckle::sim::integrator::DynSystem;
    use knuckle::sim::simulation::HOIST_TOLERANCES;
    assert_eq!((HOIST_TOLERANCES.absolute, HOIST_TOLERANCES.absolute_rates), (1e-6, Some(1e-5)));
    for elements in [1usize, 5, 8] {
        let mut model = CraneModel::thesis("long", LOAD).unwrap();
        model.set("NWE", elements as f64).unwrap();
        let model = model.with_wire().unwrap();
        let crane = knuckle::sim::Crane::new(&model, [0.0; 3].map(MotorCommand::constant));
        let names = model.state_names();
        let positions: Vec<&String> =
            names.iter().enumerate().filter(|&(i, _)| crane.is_position(i)).map(|(_, (n, _))| n).collect();
        assert_eq!(positions.len(), 3 + 2 + 3 * elements, "NWE = {elements}: {positions:?}");
        for n in positions {
            let joint = ["mechanics.theta1", "mechanics.theta2", "mechanics.theta3"].contains(&n.as_str());
            let amount = n == "winch.stored" || n == "winch.paid_out";
            assert!(joint || amount || (n.starts_with("wire.node") && n.contains("_position_")), "{n}");
        }
    }
    let steps = |tolerances: Tolerances| {
        let model = CraneModel::thesis("long", LOAD).unwrap().with_wire().unwrap();
        let start = HoistStart { wire_length: 1.0, wire_on_reel: 150.0, offset: Vector3::new(0.1, 0.0, 0.0) };
        let q0 = Vector3::new(0.0, 86.7f64.to_radians(), -30.6f64.to_radians());
        let x0 = model.initial_full_state(q0, &start).unwrap();
        let crane = knuckle::sim::Crane::new(&model, [0.0; 3].map(MotorCommand::constant));
        let mut sim = Simulation::from_state(crane, 0.0, &x0, tolerances);
        sim.advance_to(2.0).unwrap();
        sim.steps()
    };
    let (per_state, uniform) =
        (steps(HOIST_TOLERANCES), steps(Tolerances { absolute_rates: None, ..HOIST_TOLERANCES }));
    eprintln!("2 s of swing: {per_state} steps with the per-state tolerances, {uniform} with 1e-6 on every state");
    assert!(2 * per_state < uniform, "{per_state} against {uniform} steps");
}

#[test]
fn the_crane_carries_the_hanging_load_through_its_tip() {
    let mut sim = hoisted(1.0, Vector3::zeros());
    let o = sim.observe().unwrap();
    let h = o.hoist.expect("a hoist");
    let wire_mass = 7200.0 * std::f64::consts::PI * 1e-6 * 1.0;
    let weight = (LOAD + wire_mass) * G;
    assert!((h.tension - weight).abs() <= 1e-9 * weight, "{} vs {weight} N", h.tension);
    assert!((h.tip_force - Vector3::new(0.0, 0.0, -weight)).norm() <= 1e-9 * weight);
    assert!(!h.slack);
    // Through the tip port the hanging weight is what a rigid point mass of the load and
    // the wire at the tip would be: τ_g(m0 = 0) + J_tipᵀ F = τ_g(m0 = load + wire).
    let values = |m0: f64| {
        let mut v = CraneModel::thesis("long", LOAD).unwrap().parameters;
        v[knuckle::specs::knuckle_boom::param::m0] = m0;
        knuckle::specs::knuckle_boom::parametric::Parametric { values: v.try_into().unwrap() }
    };
    use knuckle::kinematics::KinematicModel;
    let bare = values(0.0).kinematics(&o.q).unwrap();
    let rigid = values(LOAD + wire_mass).kinematics(&o.q).unwrap();
    let tip = knuckle::specs::knuckle_boom::point::tip;
    let through_port = bare.gravity + bare.point_jacobians[tip].transpose() * h.tip_force;
    assert!(
        (through_port - rigid.gravity).norm() <= 1e-9 * rigid.gravity.norm(),
        "{through_port} vs {}",
        rigid.gravity
    );
}

#[test]
fn hanging_load_stays_at_its_rest_under_the_tip_while_brake_and_threads_stick() {
    let mut sim = hoisted(1.0, Vector3::zeros());
    let o = sim.observe().unwrap();
    let (h0, tip0) = (o.hoist.unwrap(), o.tip);
    let rest = h0.load_position - o.tip;
    let (mut vertical, mut horizontal, mut fastest, mut last) = (0.0f64, 0.0f64, 0.0f64, (0.0, tip0));
    sim.advance_observed(1.0, |crane, t, x| {
        let mut dx = vec![0.0; x.len()];
        let o = crane.observe_full(t, x, &mut dx).unwrap();
        let h = o.hoist.unwrap();
        let moved = h.load_position - o.tip - rest;
        vertical = vertical.max(moved.z.abs());
        horizontal = horizontal.max(moved.xy().norm());
        fastest = fastest.max((h.motor_speed / 86.0).abs());
        // Paid-out and stored wire add up.
        assert!((h.wire_length + h.wire_on_reel - 151.0).abs() <= 1e-9);
        assert!(h.brake_stuck, "the brake slipped at {t} s");
        assert_eq!(o.threads_stuck, [true; 2], "the threads slid at {t} s");
        last = (t, o.tip);
        true
    })
    .unwrap();
    assert!(last.0 == 1.0);
    // The stuck brake holds the reel: eq. 4.24's tanh alone would let it creep at
    // atanh(7.1/40)/1000 = 1.8e-4 rad/s, and the load sink 8 µm/s.
    assert!(fastest < 1e-6, "the reel turned at {fastest} rad/s");
    assert!(vertical <= 1e-6, "the load moved {vertical} m vertically from its rest under the tip");
    // Sideways too: the arms' threads stick (eq. 4.24's tanh alone would let the
    // self-locking screws creep at s ω ≈ 0.85, the tip at about 0.3 mm/s, and the load
    // lag it by v/ω ≈ 90 µm), so the tip stays and the load hangs still under it.
    let tip_moved = (last.1 - tip0).norm();
    println!("tip moved {tip_moved:e} m, load {horizontal:e} m sideways, {vertical:e} m vertically");
    assert!(tip_moved <= 1e-6, "the tip moved {tip_moved} m");
    assert!(horizontal <= 1e-6, "the load moved {horizontal} m sideways from its rest under the tip");
}

/// The energy of the crane (its Hamiltonian with the drives' reflected inertias in B),
/// the wire and load (kinetic, gravity, elastic), the reel and drive train (½ J(L_stored) ω²)
/// and the stored wire (on the reel at z = 0: no potential energy), and that potential
/// energy alone.
fn hoisted_energy(model: &CraneModel, x: &[f64]) -> (f64, f64) {
    use knuckle::kinematics::KinematicModel;
    use knuckle::sim::{CraneState, STATE_DIM};
    let spec = knuckle::specs::knuckle_boom::parametric::Parametric {
        values: model.mechanics_parameters().try_into().unwrap(),
    };
    let (q, p) = (x.q(), x.p());
    let k = spec.kinematics(&q).unwrap();
    let kinetic = 0.5 * p.dot(&k.mass_matrix.cholesky().unwrap().solve(&p));
    let h = model.hoist.unwrap();
    let tail = &x[STATE_DIM..];
    let names = h.state_names();
    assert_eq!([&names[1].0, &names[2].0, &names[3].0], ["winch.reel_speed", "winch.stored", "winch.paid_out"]);
    let (omega, stored, paid_out) = (tail[1], tail[2], tail[3]);
    let tip = k.point_positions[knuckle::specs::knuckle_boom::point::tip];
    let inputs = WireInputs { tip, tip_velocity: Vector3::zeros(), paid_out, payout_rate: 0.0, load: LOAD, gravity: G };
    let (wire_kinetic, wire_gravity, elastic) = h.wire.energy(&inputs, h.wire_state(tail));
    let reel = 0.5 * h.winch.reel_inertia(stored) * omega * omega;
    let potential = k.potential_energy + wire_gravity + elastic;
    (kinetic + wire_kinetic + reel + potential, potential)
}

#[test]
fn crane_wire_reel_and_drive_train_conserve_energy_while_the_reel_turns() {
    // Friction, damping and drives off: the screws and the slewing ring without
    // friction, the wire without damping, the brake without pad force, every motor's
    // circuit open. The arms swing about their hanging rest while the base turns, the
    // load swings on the wire, and its weight pays the wire out, turning the reel.
    let mut model = CraneModel::thesis("short", LOAD).unwrap();
    for name in ["TS_mu_s", "TS_mu_c", "TS_mu_v", "SR_mu_s", "SR_mu_c", "SR_mu_v", "sigma", "BR_FN", "BR_mu_v"] {
        model.set(name, 0.0).unwrap();
    }
    let model = model.with_wire().unwrap();
    let q0 = Vector3::new(0.0, -60f64.to_radians(), -30f64.to_radians());
    let start = HoistStart { wire_length: 1.0, wire_on_reel: 150.0, offset: Vector3::new(0.1, 0.05, 0.0) };
    let mut x0 = model.initial_full_state(q0, &start).unwrap();
    {
        use knuckle::kinematics::KinematicModel;
        use knuckle::sim::CraneState;
        let spec = knuckle::specs::knuckle_boom::parametric::Parametric {
            values: model.mechanics_parameters().try_into().unwrap(),
        };
        let b = spec.kinematics(&q0).unwrap().mass_matrix;
        x0.set_p(&(b * Vector3::new(0.5, 0.0, 0.0)));
    }
    let mut crane = knuckle::sim::Crane::new(&model, [0.0; 3].map(MotorCommand::constant));
    crane.motor_failures = [Some(0.0); 3];
    crane.hoist_command.motor_failure = Some(0.0);
    let (e0, v0) = hoisted_energy(&model, &x0);
    let (mut worst, mut exchanged, mut step) = (0.0f64, 0.0f64, 0usize);
    let x = Rk4 { step: 5e-6 }
        .integrate_dyn(&mut crane, 0.0, &x0, 5.0, |_, x| {
            step += 1;
            if step.is_multiple_of(200) {
                let (e, v) = hoisted_energy(&model, x);
                worst = worst.max((e - e0).abs());
                exchanged = exchanged.max((v - v0).abs());
            }
        })
        .unwrap();
    let (e, _) = hoisted_energy(&model, &x);
    worst = worst.max((e - e0).abs());
    // The reel turned: the load's weight paid out metres of wire.
    let tail = &x[knuckle::sim::STATE_DIM..];
    assert!(tail[3] > 2.0, "only {} m paid out", tail[3] - 1.0);
    assert!((tail[2] + tail[3] - 151.0).abs() <= 1e-9);
    // The test means something only if energy moved between the forms.
    assert!(exchanged > 100.0, "only {exchanged} J exchanged");
    assert!(worst <= 1e-6 * exchanged, "energy drift {worst:e} J of {exchanged} J exchanged");
}

#[test]
fn released_load_swings_under_the_held_crane_with_the_pendulum_period() {
    let mut sim = hoisted(1.0, Vector3::new(0.1, 0.0, 0.0));
    let mut xs = Vec::new();
    let mut lengths = Vec::new();
    sim.advance_observed(0.95, |crane, t, x| {
        let mut dx = vec![0.0; x.len()];
        let o = crane.observe_full(t, x, &mut dx).unwrap();
        let rel = o.hoist.unwrap().load_position - o.tip;
        xs.push((t, rel.x));
        lengths.push(rel.norm());
        true
    })
    .unwrap();
    let ell = lengths.iter().sum::<f64>() / lengths.len() as f64;
    let want = 2.0 * std::f64::consts::PI * (ell / G).sqrt();
    // Less than one period before the 0.99 s hold ends: the swing from its turning
    // points, x(t) = A cos(2π t/T), has its first zero at T/4 and its minimum at T/2.
    let first_zero = xs
        .windows(2)
        .find(|w| w[0].1 > 0.0 && w[1].1 <= 0.0)
        .map(|w| w[0].0 + w[0].1 / (w[0].1 - w[1].1) * (w[1].0 - w[0].0));
    let got = 4.0 * first_zero.expect("the load swings through the vertical");
    assert!((got - want).abs() <= 0.01 * want, "period {got} s vs 2π√(ℓ/g) = {want} s");
}

// --- Hoisting scenarios -------------------------------------------------------------

use knuckle::scenario::run::{run, Sample};
use knuckle::scenario::Scenario;

fn run_built_in(name: &str) -> Vec<Sample> {
    let s = Scenario::built_in(name).unwrap();
    let model = s.model(None, &[]).unwrap();
    run(&s, &model).unwrap().samples
}

/// The effective mass of the free drive train on the line [kg] with 150 m on the reel:
/// reel, stored wire, pulley and motor side reflected through the reel's radius, plus
/// the load and the paid-out wire, from E.1's values.
fn drive_train_mass(paid_out: f64) -> (f64, f64) {
    let rho_a = 7200.0 * std::f64::consts::PI * 1e-6;
    let d = (150.0 * 0.002f64.powi(2) / (0.13 * 0.7) + 0.04f64.powi(2)).sqrt();
    let stored = 0.5 * rho_a * 150.0 * (d * d + 0.04 * 0.04) / 4.0;
    let inertia = 0.0099 + stored + 5.5e-5 * 4.0 + (1.21e-4 + 1.73e-6) * 86.0f64.powi(2);
    let r = d / 2.0;
    (inertia / (r * r) + LOAD + rho_a * paid_out, r)
}

#[test]
fn brake_test_falls_with_the_free_drive_train_and_stops_on_the_brake() {
    let samples = run_built_in("brake-test");
    let at = |t: f64| samples.iter().find(|s| s.t >= t).unwrap().observation.hoist.unwrap();
    let rho_a = 7200.0 * std::f64::consts::PI * 1e-6;
    // 1-3 s: the motor's circuit is open and the brake released: the weight of load and
    // wire accelerates the whole train (about 460 kg on the line).
    // The line pull is the weight of load and wire less that of a wire column from the
    // reel at the base (z = 0) up to the tip.
    let column = rho_a * G * samples[0].observation.tip.z;
    let (m, r) = drive_train_mass(1.0);
    let fall = ((LOAD + rho_a * 1.0) * G - column) / m;
    let (a, b) = (at(1.5), at(2.9));
    let got = -(b.load_velocity.z - a.load_velocity.z) / (2.9 - 1.5);
    assert!((got - fall).abs() <= 0.02 * fall, "fall {got} m/s² vs the train's {fall}");
    assert!(b.current == 0.0 && b.brake_signal == 0.0);
    // After 3 s the brake slides at μc F_N = 30 N m: deceleration (τ_b/r − W)/m.
    let (m, _) = drive_train_mass(b.wire_length);
    let brake = (0.006 * 5000.0 / r - (LOAD + rho_a * b.wire_length) * G + column) / m;
    let (c, d) = (at(3.05), at(3.3));
    let got = (d.load_velocity.z - c.load_velocity.z) / (3.3 - 3.05);
    assert!((got - brake).abs() <= 0.05 * brake, "deceleration {got} m/s² vs the brake's {brake}");
    assert!(c.brake_signal == 1.0 && c.brake_torque > 29.0);
    // Then it sticks and holds: the reel below 1e-4 rad/s for the last second.
    let held: Vec<_> = samples.iter().filter(|s| s.t >= 4.0).map(|s| s.observation.hoist.unwrap()).collect();
    assert!(samples.last().unwrap().t >= 5.0 - 1e-9 && held.len() > 10);
    for h in &held {
        assert!((h.motor_speed / 86.0).abs() < 1e-4, "reel at {} rad/s", h.motor_speed / 86.0);
        assert!(h.brake_stuck && h.load_velocity.z.abs() < 0.01);
    }
}

#[test]
fn hoist_lifts_16_kg_at_the_winchs_line_speed_and_keeps_every_metre_of_wire() {
    let samples = run_built_in("hoist");
    let winch = e1_winch();
    let mut peak_current = 0.0f64;
    let mut over_since: Option<f64> = None;
    let mut longest_over = 0.0f64;
    for s in &samples {
        let h = s.observation.hoist.unwrap();
        assert!(
            (h.wire_length + h.wire_on_reel - 152.0).abs() <= 1e-9,
            "at {} s: {}",
            s.t,
            h.wire_length + h.wire_on_reel
        );
        peak_current = peak_current.max(h.current.abs());
        if h.current.abs() > 5.5 * 1.1 {
            let since = *over_since.get_or_insert(s.t);
            longest_over = longest_over.max(s.t - since);
        } else {
            over_since = None;
        }
    }
    assert!(longest_over < 0.05, "current above 5.5 A + 10 % for {longest_over} s (peak {peak_current} A)");
    // Full speed hauling in (t = 4-5 s): the line speed of the motor's constants at the
    // tension and the reel diameter of the moment, within 3 %.
    let s = samples.iter().find(|s| s.t >= 4.5).unwrap();
    let h = s.observation.hoist.unwrap();
    let line = winch.line_speed(h.motor_speed / 86.0, h.wire_on_reel);
    let want = winch.steady_line_speed(-24.0, h.tension, h.wire_on_reel);
    assert!((line - want).abs() <= 0.03 * want.abs(), "line speed {line} vs {want} m/s");
    assert!((h.load_velocity.z + line).abs() <= 0.01 * want.abs(), "the load rises with the line");
    // About 1 m hoisted, then stopped.
    let first = samples[0].observation.hoist.unwrap();
    let last = samples.last().unwrap().observation.hoist.unwrap();
    let lifted = last.load_position.z - first.load_position.z;
    assert!((lifted - 0.93).abs() < 0.1, "lifted {lifted} m");
    assert!(last.load_velocity.z.abs() < 0.02 && last.brake_signal > 0.5, "{last:?}");
}

#[test]
fn pendulum_release_swings_with_the_pendulum_period() {
    let s = Scenario::built_in("pendulum-release").unwrap();
    let model = s.model(None, &[]).unwrap();
    let samples = run(&s, &model).unwrap().samples;
    let rel: Vec<(f64, f64)> =
        samples.iter().map(|s| (s.t, s.observation.hoist.unwrap().load_position.x - s.observation.tip.x)).collect();
    let lengths: Vec<f64> =
        samples.iter().map(|s| (s.observation.hoist.unwrap().load_position - s.observation.tip).norm()).collect();
    let ell = lengths.iter().sum::<f64>() / lengths.len() as f64;
    let want = 2.0 * std::f64::consts::PI * (ell / G).sqrt();
    let got = period(&rel);
    assert!((got - want).abs() <= 0.01 * want, "period {got} s vs 2π√(ℓ/g) = {want} s");
}

#[test]
fn bad_hoisting_tables_are_errors_at_their_line() {
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/brake-test.toml")).unwrap();
    let cases: [(&str, &str, &str); 8] = [
        ("wire_length_m = 1.0", "wire_length_m = 0.05", "at least 0.1 m"),
        ("wire_length_m = 1.0", "wire_length_m = 1.0\nelements = 0", "1 to 1000 elements"),
        ("kind = \"wire\"", "kind = \"rigid\"", "does not apply to kind = \"rigid\""),
        ("kind = \"wire\"", "kind = \"chain\"", "unknown kind `chain`"),
        ("apply_s = 3.0", "apply_s = 0.5", "must be after release_s"),
        ("value = 0.0", "value = 2.0", "normalized speed in [-1, 1]"),
        ("kind = \"step\"", "kind = \"spin\"", "known: step, pulse, track"),
        ("wire_on_reel_m = 150.0", "wire_on_reel_m = -1.0", "must not be negative"),
    ];
    for (from, to, message) in cases {
        let text = base.replacen(from, to, 1);
        let e = Scenario::parse(&text, "t.toml", std::path::Path::new(".")).unwrap_err();
        let line = text.lines().position(|l| l.contains(to.lines().last().unwrap())).unwrap() + 1;
        assert!(e.to_string().contains(message), "{to}: {e}");
        assert!(e.line == line || (from.starts_with("kind") && e.line > 0), "{to}: line {} vs {line}: {e}", e.line);
    }
    // A [winch] without a wire, and wire parameters out of range.
    let rigid = base.replace("[load]\nkind = \"wire\"\nwire_length_m = 1.0\nwire_on_reel_m = 150.0\n", "");
    let e = Scenario::parse(&rigid, "t.toml", std::path::Path::new(".")).unwrap_err();
    assert!(e.to_string().contains("[winch] needs the load on the wire"), "{e}");
    for p in ["Dw = 0", "Ew = 0", "RhoWire = 0"] {
        let text = format!("{base}\n[parameters]\n{p}\n");
        let e = Scenario::parse(&text, "t.toml", std::path::Path::new(".")).unwrap_err();
        assert!(e.to_string().contains(p.split(' ').next().unwrap()), "{p}: {e}");
        assert_eq!(e.line, text.lines().count(), "{p}: {e}");
    }
}

/// RMS of the winch's tracking error over `t ≥ from` (trapezoidal in time).
fn rms_winch_error(samples: &[Sample], from: f64) -> f64 {
    let e: Vec<(f64, f64)> =
        samples.iter().map(|s| (s.t, s.observation.hoist.unwrap().tracking_error)).filter(|s| s.0 >= from).collect();
    let (mut sum, mut span) = (0.0, 0.0);
    for w in e.windows(2) {
        let dt = w[1].0 - w[0].0;
        sum += dt * (w[0].1 * w[0].1 + w[1].1 * w[1].1) / 2.0;
        span += dt;
    }
    (sum / span).sqrt()
}

/// RMS error over `t ≥ from` of the best follower of the wave z = A(cos ω(t − start) − 1)
/// whose speed is limited to `up` [m/s] raising the load and `down` lowering it: it runs
/// with the wave wherever the wave is slower than that and at full speed towards it
/// wherever it has fallen behind. No winch limited to those speeds can do better.
fn best_follower_rms(amplitude: f64, period: f64, start: f64, end: f64, up: f64, down: f64, from: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI / period;
    let dt = 1e-5;
    let (mut z, mut sum, mut span) = (0.0f64, 0.0, 0.0);
    let mut t = start;
    while t < end {
        let reference = amplitude * ((w * (t - start)).cos() - 1.0);
        let rate = -amplitude * w * (w * (t - start)).sin();
        let error = reference - z;
        let speed = if error.abs() < 1e-9 {
            rate.clamp(-down, up)
        } else if error > 0.0 {
            up
        } else {
            -down
        };
        if t >= from {
            sum += error * error * dt;
            span += dt;
        }
        z += speed * dt;
        t += dt;
    }
    (sum / span).sqrt()
}

#[test]
fn load_follows_the_wave_with_150_m_on_the_reel_and_not_with_100_m() {
    let s = Scenario::built_in("load-follow-wave").unwrap();
    let winch = e1_winch();
    let weight = (LOAD + 7200.0 * std::f64::consts::PI * 1e-6) * G;
    // The wave's peak speed against the winch's free line speed hauling in the load.
    let (amplitude, period, start) = (0.1, 2.8, 1.0);
    let peak = amplitude * 2.0 * std::f64::consts::PI / period;
    let free = |stored: f64| -winch.steady_line_speed(-24.0, weight, stored);
    assert!(free(150.0) > peak && free(100.0) < peak, "free {} / {} m/s, wave {peak}", free(150.0), free(100.0));
    // The bound: the best any winch could do with 100 m on the reel, raising the load
    // no faster than its free line speed and lowering it no faster than its no-load
    // speed (the speed loop's MaxRpm). With 150 m the winch must follow more closely
    // than that; with 100 m it cannot meet it.
    let no_load = winch.steady_line_speed(24.0, 0.0, 100.0);
    let from = start + period;
    let bound = best_follower_rms(amplitude, period, start, s.duration, free(100.0), no_load, from);
    let model = s.model(None, &[]).unwrap();
    let result = run(&s, &model).unwrap();
    let rms = rms_winch_error(&result.samples, from);
    let mut short = s.clone();
    short.hoist.as_mut().unwrap().wire_on_reel = Some(100.0);
    let rms_short = rms_winch_error(&run(&short, &model).unwrap().samples, from);
    eprintln!(
        "load-follow-wave: free line speed {:.4} / {:.4} m/s (150 / 100 m), wave {peak:.4} m/s; RMS {:.2} mm (150 m), {:.2} mm (100 m), bound {:.2} mm",
        free(150.0),
        free(100.0),
        rms * 1e3,
        rms_short * 1e3,
        bound * 1e3
    );
    assert!(rms < bound, "150 m: RMS {rms} m against {bound} m");
    assert!(rms_short > bound, "100 m on the reel cannot follow, yet RMS {rms_short} m is within {bound} m");
    // The wire stays taut and the tension near the load's weight: the loop does not
    // ring on the wire's bounce.
    let tension = result.samples.iter().map(|x| x.observation.hoist.unwrap().tension).fold(0.0, f64::max);
    assert!(result.samples.iter().all(|x| !x.observation.hoist.unwrap().slack), "the wire went slack");
    assert!(tension < 1.2 * weight, "peak tension {tension} N against the weight {weight} N");
}

#[test]
fn load_follow_wave_agrees_with_rk4_over_its_first_3_s() {
    // The check of the adaptive solver on the wire: the load's height against a
    // 1 µs RK4 over the first 3 s (the start-up hold, the wave's first period).
    let s = Scenario::built_in("load-follow-wave").unwrap();
    let model = s.model(None, &[]).unwrap();
    let sim = s.simulation(&model).unwrap();
    let x0 = sim.state().to_vec();
    let mut crane = sim.crane().clone();
    let adaptive = run(&s, &model).unwrap().samples;
    // And at looser tolerances, as users may trade accuracy for speed: `--rtol 1e-6
    // --atol 1e-5` and `--rtol 1e-5 --atol 1e-4` (0.1 mm on the positions, 1 mm/s on
    // the velocities).
    let loose_runs: Vec<(f64, f64, Vec<Sample>)> = [(1e-6, 1e-5), (1e-5, 1e-4)]
        .into_iter()
        .map(|(rtol, atol)| {
            let mut loose = s.clone();
            loose.solver.relative_tolerance = Some(rtol);
            loose.solver.absolute_tolerance = Some(atol);
            (rtol, atol, run(&loose, &model).unwrap().samples)
        })
        .collect();
    let mut reference: Vec<(f64, f64)> = Vec::new();
    let tail = knuckle::sim::STATE_DIM;
    let hoist = model.hoist.unwrap();
    Rk4 { step: 1e-6 }
        .integrate_hybrid_dyn(&mut crane, 0.0, &x0, 3.0, |_, t, x| {
            if reference.last().is_none_or(|(last, _)| t - last >= 1e-3) {
                reference.push((t, hoist.load_height(&x[tail..])));
            }
            true
        })
        .unwrap();
    assert!(reference.last().unwrap().0 > 2.99);
    let moved = reference.iter().map(|r| (r.1 - reference[0].1).abs()).fold(0.0, f64::max);
    assert!(moved > 0.15, "the load follows the wave down by 0.2 m, yet moved {moved} m");
    let worst_of = |adaptive: &[Sample]| {
        let mut worst = 0.0f64;
        for &(t, z) in &reference {
            let i = adaptive.partition_point(|s| s.t < t).clamp(1, adaptive.len() - 1);
            let (a, b) = (&adaptive[i - 1], &adaptive[i]);
            let (za, zb) = (a.observation.hoist.unwrap().load_position.z, b.observation.hoist.unwrap().load_position.z);
            let z_adaptive = if b.t > a.t { za + (zb - za) * (t - a.t) / (b.t - a.t) } else { zb };
            worst = worst.max((z_adaptive - z).abs());
        }
        worst
    };
    let worst = worst_of(&adaptive);
    let steps = |samples: &[Sample]| samples.iter().filter(|s| s.t <= 3.0).count();
    eprintln!("load-follow-wave: adaptive and RK4 within {worst:e} m over 3 s ({} samples)", steps(&adaptive));
    assert!(worst < 0.5e-3, "adaptive and RK4 differ by {worst} m in the load's z");
    let mut fewer = steps(&adaptive);
    for (rtol, atol, samples) in &loose_runs {
        let worst = worst_of(samples);
        eprintln!("  at rtol {rtol:e}, atol {atol:e}: within {worst:e} m ({} samples)", steps(samples));
        assert!(worst < 0.5e-3, "at rtol {rtol:e} adaptive and RK4 differ by {worst} m in the load's z");
        assert!(steps(samples) < fewer, "at rtol {rtol:e}: {} samples, no fewer than at a tighter one", steps(samples));
        fewer = steps(samples);
    }
}

#[test]
fn lab_tests_with_the_load_on_the_wire_travel_as_with_it_rigid() {
    use knuckle::scenario::run::travel_time;
    let run_of = |name: &str| {
        let s = Scenario::built_in(name).unwrap();
        let model = s.model(None, &[]).unwrap();
        (s.clone(), run(&s, &model).unwrap())
    };
    for n in [1, 2] {
        let (s, rigid) = run_of(&format!("lab-test-{n}"));
        let (_, wire) = run_of(&format!("lab-test-{n}-wire"));
        let stop = s.stop_at.unwrap();
        let (a, b) = (travel_time(&rigid, stop).unwrap(), travel_time(&wire, stop).unwrap());
        eprintln!("lab test {n}: travel {a:.3} s rigid, {b:.3} s on the wire");
        // The load swings a little as the arm starts and stops; the travel hardly moves.
        assert!((a - b).abs() <= 0.01, "lab test {n}: {a} s rigid vs {b} s on the wire");
        assert!(wire.samples.iter().all(|s| !s.observation.hoist.unwrap().slack), "the wire stays taut");
    }
    // Lab test 3's slew pulse sets the load swinging: the slew rate and its run-out
    // after 2.1 s change by the pendulum's reaction.
    let (_, rigid) = run_of("lab-test-3");
    let (_, wire) = run_of("lab-test-3-wire");
    let end = |r: &knuckle::scenario::run::Run| r.samples.last().unwrap().observation.q[0].to_degrees();
    let peak =
        |r: &knuckle::scenario::run::Run| r.samples.iter().map(|s| s.observation.currents[0].abs()).fold(0.0, f64::max);
    eprintln!(
        "lab test 3: slew angle at 5 s {:.2} deg rigid, {:.2} deg on the wire; peak lower current {:.2} / {:.2} A",
        end(&rigid),
        end(&wire),
        peak(&rigid),
        peak(&wire)
    );
    assert!((end(&rigid) - end(&wire)).abs() < 2.0);
    let swing = wire.samples.iter().map(|s| {
        let h = s.observation.hoist.unwrap();
        (h.load_position - s.observation.tip).xy().norm()
    });
    let swing = swing.fold(0.0, f64::max);
    eprintln!("lab test 3: the load swings out up to {:.1} mm", swing * 1e3);
    assert!(swing > 1e-3, "the slew pulse sets the load swinging");
}

#[test]
fn brake_test_summary_gives_the_fall_of_the_free_train_and_the_brake() {
    let s = Scenario::built_in("brake-test").unwrap();
    let model = s.model(None, &[]).unwrap();
    let result = run(&s, &model).unwrap();
    let line = knuckle::io::summary::summary(&s, &result);
    let number_after = |key: &str| -> f64 {
        let rest = &line[line.find(key).unwrap_or_else(|| panic!("{key} in {line}")) + key.len()..];
        rest.split_whitespace().next().unwrap().parse().unwrap()
    };
    // Closed form: 2 s of free fall of the train, a = W/m, then the brake's deceleration
    // (τ_b/r − W)/m until it stops.
    let rho_a = 7200.0 * std::f64::consts::PI * 1e-6;
    let (m, r) = drive_train_mass(1.0);
    let weight = (LOAD + rho_a) * G;
    let (a, b) = (weight / m, (0.006 * 5000.0 / r - weight) / m);
    let v = a * 2.0;
    let fall = 0.5 * a * 4.0 + v * v / (2.0 * b);
    let got = number_after("load fell up to ") * 1e-3;
    assert!((got - fall).abs() <= 0.03 * fall, "fall {got} m vs {fall} m: {line}");
    // The stop pulls harder than the weight: m0 (g + deceleration) at least.
    let tension = number_after("peak wire tension ");
    assert!(tension > LOAD * (G + b), "{tension} N: {line}");
}

#[test]
fn a_failed_crane_motor_carries_no_current_and_the_screws_hold_the_arm() {
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/lab-test-1.toml")).unwrap();
    let text = base.replace("start_s = 0.0", "start_s = 0.0\nmotor_failure_s = 3.0");
    let s = Scenario::parse(&text, "t.toml", std::path::Path::new(".")).unwrap();
    assert_eq!(s.motor_failures, [Some(3.0), None, None]);
    let model = s.model(None, &[]).unwrap();
    let samples = run(&s, &model).unwrap().samples;
    let before = samples.iter().rfind(|x| x.t < 3.0).unwrap();
    assert!(before.observation.currents[0] > 1.0 && before.observation.link_rates[0] > 1e-3, "driving before");
    // From 3 s on: no current, no voltage; the self-locking screws stop the arm.
    for x in samples.iter().filter(|x| x.t >= 3.0) {
        assert_eq!((x.observation.currents[0], x.observation.voltages[0]), (0.0, 0.0), "at {} s", x.t);
    }
    let last = samples.last().unwrap();
    assert!(last.t == 15.0 && !last.observation.stops[0].at_upper_stop, "the stop is not reached");
    assert!(last.observation.link_rates[0].abs() < 1e-4, "held: {} m/s", last.observation.link_rates[0]);
    let at = |t: f64| samples.iter().find(|x| x.t >= t).unwrap().observation.link_lengths[0];
    assert!((at(14.0) - at(5.0)).abs() < 1e-3, "the arm stays: {} -> {} m", at(5.0), at(14.0));
    // A negative failure time is refused at its line.
    let bad = base.replace("start_s = 0.0", "start_s = 0.0\nmotor_failure_s = -1.0");
    let e = Scenario::parse(&bad, "t.toml", std::path::Path::new(".")).unwrap_err();
    assert!(e.to_string().contains("motor_failure_s must not be negative"), "{e}");
    assert_eq!(e.line, bad.lines().position(|l| l.contains("motor_failure_s")).unwrap() + 1);
}
