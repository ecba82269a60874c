//! The winch of section 4.2.4 (fig. 4.17) as a part: the EC60 motor ([`DcMotor`]) →
//! gearbox (`WGR`, efficiency `WGE`, eq. 4.23) → motor pulley (`PMRI`) → belt (`BDR`,
//! `BDE`) → reel (`RRI`, plus the wire stored on it), with the reel's diameter
//! following the stored wire (eq. 4.28) and the line speed ω·D/2 (the MTF of fig.
//! 4.17). The brake ([`crate::drives::brake`]) acts on the reel shaft.
//!
//! Choices where the thesis leaves one (docs/physics.md):
//! - the drive train is rigid (one speed state, the reel's): the motor turns at
//!   `WGR·BDR` times the reel's speed;
//! - inertias are reflected losslessly (ratio²), as the spec does for the other
//!   drives; the efficiencies act on the motor's torque only;
//! - the stored wire's inertia is that of a thick annulus of the stored mass between
//!   `Dr0` and D (eq. 4.29 as printed uses a density where a mass per length is
//!   needed, and `D² − Dr0²` where an annulus has `D² + Dr0²`);
//! - positive speed, set-point and line speed pay out (the thesis's sign, L1258-1267).

use crate::drives::motor::DcMotor;
use crate::sim::parts::{defaults, parameter_table, ParameterDef, Part, StateDef, EFFICIENCY};

parameter_table! {
    /// The winch's parameters (appendix E.1, tables 5.29-5.32). The EC60's supply and
    /// current limit have no E.1 name: the EC 60's 24 V nominal voltage and 5.5 A
    /// maximum continuous current (table 5.31) are taken as the winch controller's
    /// voltage range and current limit.
    pub const PARAMETERS; pub mod param;
    EC60TI, "H", [1e-6, 0.1], 0.000188, "EC60 terminal inductance (E.1)";
    EC60TR, "ohm", [1e-3, 100.0], 0.307, "EC60 terminal resistance (E.1)";
    EC60TC, "N m/A", [1e-3, 1.0], 0.0534, "EC60 torque constant (E.1)";
    EC60SC, "rpm/V", [1.0, 10000.0], 179.0, "EC60 speed constant (E.1)";
    EC60RI, "kg m^2", [0.0, 1.0], 0.000121, "EC60 rotor inertia (E.1)";
    W_Supply, "V", [f64::MIN_POSITIVE, 1000.0], 24.0, "winch motor voltage range +-W_Supply (EC 60 nominal voltage, table 5.31)";
    W_C_Limit, "A", [f64::MIN_POSITIVE, 100.0], 5.5, "winch motor current limit (EC 60 maximum continuous current, table 5.31)";
    WGR, "1", [f64::MIN_POSITIVE, 10000.0], 43.0, "winch gearbox reduction (E.1, table 5.32)";
    WGE, "1", EFFICIENCY, 0.75, "winch gearbox efficiency (E.1, table 5.32)";
    WGI, "kg m^2", [0.0, 1.0], 1.73e-6, "winch gearbox inertia, at its input (E.1, table 5.32)";
    PMRI, "kg m^2", [0.0, 1.0], 5.5e-5, "motor pulley inertia, on the gearbox output (E.1, table 5.30)";
    BDR, "1", [f64::MIN_POSITIVE, 1000.0], 2.0, "belt drive reduction (E.1; pulleys 120/60 mm, table 5.30)";
    BDE, "1", EFFICIENCY, 0.9, "belt drive efficiency (E.1)";
    RRI, "kg m^2", [0.0, 100.0], 0.0099, "reel assembly inertia, without the stored wire (E.1)";
    Dr0, "m", [1e-3, 10.0], 0.04, "empty reel diameter (E.1, table 5.29)";
    Wr, "m", [1e-3, 10.0], 0.13, "reel internal width (E.1, table 5.29)";
    fw, "1", [f64::MIN_POSITIVE, 1.0], 0.7, "packing coefficient of the wire on the reel (E.1, eq. 4.28)";
    WireOnReel, "m", [0.0, 1e5], 150.0, "wire stored on the reel at the start (E.1; 150 m in L2427, L2434)";
}

/// The reel: its geometry and the wire packed on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reel {
    /// Empty reel diameter D_r0 \[m\] (`Dr0`).
    pub empty_diameter: f64,
    /// Internal width w_r \[m\] (`Wr`).
    pub width: f64,
    /// Packing coefficient f_w \[1\] (`fw`).
    pub packing: f64,
    /// Inertia of the reel assembly without wire [kg m²] (`RRI`).
    pub inertia: f64,
}

impl Reel {
    /// Diameter of the reel with `stored` metres of wire of diameter `wire_diameter`
    /// \[m\] on it, eq. 4.28: D = √(L_wr D_w² / (w_r f_w) + D_r0²).
    pub fn diameter(&self, stored: f64, wire_diameter: f64) -> f64 {
        let stored = stored.max(0.0);
        (stored * wire_diameter * wire_diameter / (self.width * self.packing)
            + self.empty_diameter * self.empty_diameter)
            .sqrt()
    }

    /// Wire stored when the diameter is `diameter` \[m\] (eq. 4.28 inverted): the reel's
    /// capacity up to a given diameter.
    pub fn stored_at_diameter(&self, diameter: f64, wire_diameter: f64) -> f64 {
        (diameter * diameter - self.empty_diameter * self.empty_diameter) * self.width * self.packing
            / (wire_diameter * wire_diameter)
    }

    /// Inertia of the stored wire [kg m²] (eq. 4.29, corrected): a thick annulus of mass
    /// `mass_per_length`·`stored` between D_r0 and D, ½ m (D² + D_r0²)/4.
    pub fn stored_wire_inertia(&self, stored: f64, wire_diameter: f64, mass_per_length: f64) -> f64 {
        let d = self.diameter(stored, wire_diameter);
        0.5 * mass_per_length * stored.max(0.0) * (d * d + self.empty_diameter * self.empty_diameter) / 4.0
    }
}

/// The winch's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Winch {
    /// The EC60 motor.
    pub motor: DcMotor,
    /// Rotor inertia [kg m²] (`EC60RI`).
    pub rotor_inertia: f64,
    /// Supply: the motor voltage lies in ±`supply` \[V\] (`W_Supply`).
    pub supply: f64,
    /// Motor current limit of the winch's speed controller \[A\] (`W_C_Limit`).
    pub current_limit: f64,
    /// Gearbox reduction (`WGR`).
    pub gear_ratio: f64,
    /// Gearbox efficiency (`WGE`).
    pub gear_efficiency: f64,
    /// Gearbox inertia at its input [kg m²] (`WGI`).
    pub gear_inertia: f64,
    /// Motor pulley inertia [kg m²] (`PMRI`).
    pub pulley_inertia: f64,
    /// Belt reduction (`BDR`).
    pub belt_ratio: f64,
    /// Belt efficiency (`BDE`).
    pub belt_efficiency: f64,
    /// The reel.
    pub reel: Reel,
    /// Wire on the reel at the start \[m\] (`WireOnReel`).
    pub initial_stored: f64,
    /// Diameter of the wire \[m\] (`Dw`, of the wire's table).
    pub wire_diameter: f64,
    /// Mass per length of the wire [kg/m] (`RhoWire`·π`Dw`²/4).
    pub wire_mass_per_length: f64,
}

/// The thesis's values of [`PARAMETERS`].
pub const WINCH_DEFAULTS: [f64; 18] = defaults::<18>(PARAMETERS);

impl Winch {
    /// The winch of the values `v` of [`PARAMETERS`] winding a wire of diameter
    /// `wire_diameter` \[m\] and mass per length `wire_mass_per_length` [kg/m].
    pub fn from_table(v: &[f64], wire_diameter: f64, wire_mass_per_length: f64) -> Winch {
        Winch {
            // The EC60's rows are in the order of the DC motor's table.
            motor: DcMotor::from_table(&v[param::EC60TI..=param::EC60SC]),
            rotor_inertia: v[param::EC60RI],
            supply: v[param::W_Supply],
            current_limit: v[param::W_C_Limit],
            gear_ratio: v[param::WGR],
            gear_efficiency: v[param::WGE],
            gear_inertia: v[param::WGI],
            pulley_inertia: v[param::PMRI],
            belt_ratio: v[param::BDR],
            belt_efficiency: v[param::BDE],
            reel: Reel {
                empty_diameter: v[param::Dr0],
                width: v[param::Wr],
                packing: v[param::fw],
                inertia: v[param::RRI],
            },
            initial_stored: v[param::WireOnReel],
            wire_diameter,
            wire_mass_per_length,
        }
    }

    /// Motor revolutions per reel revolution, `WGR`·`BDR`.
    pub fn total_ratio(&self) -> f64 {
        self.gear_ratio * self.belt_ratio
    }

    /// Efficiency of the train on the motor's torque, `WGE`·`BDE`.
    pub fn efficiency(&self) -> f64 {
        self.gear_efficiency * self.belt_efficiency
    }

    /// Reel diameter \[m\] with `stored` metres on the reel (eq. 4.28).
    pub fn reel_diameter(&self, stored: f64) -> f64 {
        self.reel.diameter(stored, self.wire_diameter)
    }

    /// Inertia of the whole train at the reel [kg m²] with `stored` metres on the reel:
    /// reel and stored wire, the pulley ×`BDR`², rotor and gearbox ×(`WGR`·`BDR`)².
    pub fn reel_inertia(&self, stored: f64) -> f64 {
        let n = self.total_ratio();
        self.reel.inertia
            + self.reel.stored_wire_inertia(stored, self.wire_diameter, self.wire_mass_per_length)
            + self.pulley_inertia * self.belt_ratio * self.belt_ratio
            + (self.rotor_inertia + self.gear_inertia) * n * n
    }

    /// Torque on the reel shaft other than the brake's [N m], positive paying out, with
    /// armature current `current` \[A\], the wire's `line_pull` \[N\], reel speed
    /// `reel_speed` [rad/s] and `stored` metres on the reel: the motor's torque through
    /// the train, η n k_t i, the pull's P·D/2, and −½ (dJ/dL_w) (D/2) ω² from the
    /// stored wire's inertia changing as it pays out (the reel's Lagrange equation with
    /// J(L_w): dJ/dL_stored = ρA (D/2)², the wire leaving at the reel's radius).
    pub fn driving_torque(&self, current: f64, line_pull: f64, reel_speed: f64, stored: f64) -> f64 {
        let radius = 0.5 * self.reel_diameter(stored);
        let inertia_slope = if stored > 0.0 { self.wire_mass_per_length * radius * radius } else { 0.0 };
        self.efficiency() * self.total_ratio() * self.motor.torque(current)
            + line_pull * radius
            + 0.5 * inertia_slope * radius * reel_speed * reel_speed
    }

    /// Line speed [m/s] (positive paying out) at reel speed `reel_speed` [rad/s] with
    /// `stored` metres on the reel: the MTF ω·D/2 of fig. 4.17.
    pub fn line_speed(&self, reel_speed: f64, stored: f64) -> f64 {
        reel_speed * 0.5 * self.reel_diameter(stored)
    }

    /// Motor speed [rad/s] at reel speed `reel_speed` [rad/s].
    pub fn motor_speed(&self, reel_speed: f64) -> f64 {
        self.total_ratio() * reel_speed
    }

    /// `MaxRpm` of the winch's speed controller: the EC60's no-load speed at the supply.
    pub fn max_rpm(&self) -> f64 {
        self.motor.no_load_rpm(self.supply)
    }

    /// Line speed [m/s] per unit speed set-point with `stored` metres on the reel: the
    /// motor at [`Winch::max_rpm`] through the train and the reel's present diameter
    /// (what the winch's position loop feeds its reference's rate forward by).
    pub fn line_speed_per_set_point(&self, stored: f64) -> f64 {
        self.line_speed(self.max_rpm() * std::f64::consts::PI / 30.0 / self.total_ratio(), stored)
    }

    /// Steady line speed [m/s] at motor voltage `voltage` \[V\] with wire tension
    /// `tension` \[N\] and `stored` metres on the reel, without brake: where the motor's
    /// torque through the train balances the tension's torque on the reel and the
    /// armature current is steady.
    pub fn steady_line_speed(&self, voltage: f64, tension: f64, stored: f64) -> f64 {
        let radius = 0.5 * self.reel_diameter(stored);
        // η n k_t i + T r = 0 → i; V = R i + kₑ n ω.
        let current = -tension * radius / (self.efficiency() * self.total_ratio() * self.motor.torque_constant);
        let reel_speed =
            (voltage - self.motor.resistance * current) / (self.motor.back_emf_constant() * self.total_ratio());
        reel_speed * radius
    }
}

/// What arrives at the winch's ports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WinchInputs {
    /// Motor voltage \[V\] (from the winch's speed controller).
    pub voltage: f64,
    /// Whether the motor circuit is open (a failed motor): no current flows.
    pub open_circuit: bool,
    /// The wire's pull on the line at the reel \[N\], positive paying out
    /// ([`crate::mechanics::wire::WireOutputs::line_pull`]).
    pub line_pull: f64,
    /// Brake torque on the reel shaft [N m], against the reel's speed (from
    /// [`crate::drives::brake::Brake::torque`]).
    pub brake_torque: f64,
}

/// What the winch gives at its ports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WinchOutputs {
    /// Line speed, positive paying out [m/s]: the wire's pay-out rate.
    pub line_speed: f64,
    /// Reel diameter \[m\].
    pub reel_diameter: f64,
    /// Motor speed [rad/s] (for the speed controller).
    pub motor_speed: f64,
    /// Motor current \[A\].
    pub current: f64,
}

/// The winch's states.
pub const WINCH_STATES: &[StateDef] = &[
    StateDef { name: "current", unit: "A", description: "EC60 armature current" },
    StateDef { name: "reel_speed", unit: "rad/s", description: "reel speed, positive paying out" },
    StateDef { name: "stored", unit: "m", description: "wire stored on the reel" },
    StateDef { name: "paid_out", unit: "m", description: "wire paid out from the reel to the load" },
];

impl Part for Winch {
    const STATES: &'static [StateDef] = WINCH_STATES;
    const PARAMETERS: &'static [ParameterDef] = PARAMETERS;
    type Inputs = WinchInputs;
    type Outputs = WinchOutputs;

    /// The armature circuit, the train's speed (J ω̇ = [`Winch::driving_torque`] −
    /// brake), and the wire leaving the reel (L̇_stored = −v, L̇_paid_out = +v: what
    /// leaves the reel arrives in the wire).
    fn evaluate(&self, i: &WinchInputs, state: &[f64], rates: &mut [f64]) -> WinchOutputs {
        let (current, reel_speed, stored) = (state[0], state[1], state[2]);
        let motor_speed = self.motor_speed(reel_speed);
        let diameter = self.reel_diameter(stored);
        rates[0] = if i.open_circuit { 0.0 } else { self.motor.current_rate(i.voltage, current, motor_speed) };
        let current = if i.open_circuit { 0.0 } else { current };
        let torque = self.driving_torque(current, i.line_pull, reel_speed, stored) - i.brake_torque;
        rates[1] = torque / self.reel_inertia(stored);
        let line_speed = reel_speed * 0.5 * diameter;
        rates[2] = -line_speed;
        rates[3] = line_speed;
        WinchOutputs { line_speed, reel_diameter: diameter, motor_speed, current }
    }
}
