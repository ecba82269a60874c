//! Recordings made by knuckle itself, as a lab's data acquisition would give them: a
//! scenario run with chosen parameters, its columns at a fixed sample interval from the
//! start to where the scenario ends (its `stop_at` included), each quantised to its
//! sensor's resolution and with white Gaussian noise (`rand_distr`, seeded ChaCha8, so
//! a recording is reproduced from its seed). `examples/calibration/` is made with it,
//! and the tests make theirs.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::recording::ENCODER_COUNTS_PER_TURN;
use crate::io::outputs::{output, OutputQuantity};
use crate::scenario::run::{run_streamed, Recorded, RunOptions};
use crate::scenario::Scenario;

/// One recorded column and its sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorColumn {
    /// The output's name (`theta2_rad`).
    pub name: String,
    /// The sensor's resolution in the output's SI unit (0: none).
    pub quantum: f64,
    /// The sensor's noise, a standard deviation in the output's SI unit (0: none).
    pub noise: f64,
}

/// A synthetic recording: times \[s\] and a column of values \[SI\] per sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticRecording {
    /// The sample times, 0, Δt, 2Δt, ... up to the run's end.
    pub times: Vec<f64>,
    /// The columns' names.
    pub names: Vec<String>,
    /// Per column, per time.
    pub values: Vec<Vec<f64>>,
}

/// Runs `scenario` with `overrides` (and `configuration`) and records `columns` every
/// `interval` \[s\], the noise drawn from `seed`.
pub fn synthetic_recording(
    scenario: &Scenario,
    configuration: Option<&str>,
    overrides: &[(String, f64)],
    interval: f64,
    columns: &[SensorColumn],
    seed: u64,
) -> Result<SyntheticRecording, String> {
    let model = scenario.model(configuration, overrides).map_err(|e| e.to_string())?;
    let quantities: Vec<&OutputQuantity> = columns.iter().map(|c| output(&c.name)).collect();
    let mut times = Vec::new();
    let mut values: Vec<Vec<f64>> = columns.iter().map(|_| Vec::new()).collect();
    let options = RunOptions { output_interval: Some(interval), ..RunOptions::default() };
    run_streamed(scenario, &model, options, |s, recorded| {
        // The sample grid only (and the start): a data acquisition does not sample at events.
        if recorded == Recorded::Row || s.t == 0.0 {
            times.push(s.t);
            for (q, v) in quantities.iter().zip(&mut values) {
                v.push(q.value(s));
            }
        }
        Ok(())
    })
    .map_err(|e| e.to_string())?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for i in 0..times.len() {
        for (c, v) in columns.iter().zip(&mut values) {
            let noise: f64 = StandardNormal.sample(&mut rng);
            let x = v[i] + c.noise * noise;
            v[i] = if c.quantum > 0.0 { (x / c.quantum).round() * c.quantum } else { x };
        }
    }
    Ok(SyntheticRecording { times, names: columns.iter().map(|c| c.name.clone()).collect(), values })
}

/// The resolution \[rad\] a joint's angle has when it is counted by its motor's encoder
/// (500 counts per turn, table 5.19) through its drive: one count over the motor's turns
/// per joint radian, which `knuckle simulate` gives as the ratio of the motor's speed to
/// the joint's rate; taken here where the joint moves fastest in a run of `scenario`
/// (the ratio varies with the pose for a screw: this is its value there).
pub fn encoder_quantum(
    scenario: &Scenario,
    configuration: Option<&str>,
    overrides: &[(String, f64)],
    joint_rate: &str,
    motor_speed: &str,
) -> Result<f64, String> {
    let model = scenario.model(configuration, overrides).map_err(|e| e.to_string())?;
    let (rate, speed) = (output(joint_rate), output(motor_speed));
    let mut fastest = (0.0f64, f64::NAN);
    run_streamed(scenario, &model, RunOptions::default(), |s, _| {
        let r = rate.value(s).abs();
        if r > fastest.0 {
            fastest = (r, speed.value(s).abs());
        }
        Ok(())
    })
    .map_err(|e| e.to_string())?;
    let (r, w) = fastest;
    if !(r > 0.0 && w > 0.0) {
        return Err(format!("{joint_rate} never moves in {}", scenario.name));
    }
    Ok(std::f64::consts::TAU / ENCODER_COUNTS_PER_TURN * r / w)
}

impl SyntheticRecording {
    /// As a recording's CSV, after the comment lines `comments` (each written after `# `).
    pub fn to_csv(&self, comments: &[String]) -> String {
        let mut text: String = comments.iter().map(|c| format!("# {c}\n")).collect();
        let mut writer = csv::Writer::from_writer(Vec::new());
        let header = std::iter::once("time_s".to_string()).chain(self.names.iter().cloned());
        writer.write_record(header).expect("in memory");
        for (i, t) in self.times.iter().enumerate() {
            let row = std::iter::once(*t).chain(self.values.iter().map(|v| v[i])).map(|v| v.to_string());
            writer.write_record(row).expect("in memory");
        }
        text.push_str(&String::from_utf8(writer.into_inner().expect("in memory")).expect("numbers are ASCII"));
        text
    }
}

/// The sample interval of the example recordings \[s\]: 50 Hz.
pub const SAMPLE_INTERVAL: f64 = 0.02;

/// The current sensor's noise of the example recordings \[A\], a standard deviation:
/// 0.05 A, about 1 % of a motor controller's 5 A analogue current output.
pub const CURRENT_NOISE: f64 = 0.05;

/// One of the recordings of `examples/calibration/`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExampleRecording {
    /// Its file in `examples/calibration/`.
    pub file: &'static str,
    /// The built-in scenario it records.
    pub scenario: &'static str,
    /// The parameters that differ from appendix E.1 and tables 6.2, 6.3: the truth a
    /// calibration should recover.
    pub truth: &'static [(&'static str, f64)],
    /// The joint angle its motor's encoder counts, that joint's rate and the motor's
    /// speed (for the encoder's resolution at the joint, [`encoder_quantum`]).
    pub angle: [&'static str; 3],
    /// The motor current recorded, with [`CURRENT_NOISE`].
    pub current: &'static str,
    /// The noise's seed.
    pub seed: u64,
}

/// The recordings of `examples/calibration/` (its README says how they are used).
pub const EXAMPLES: [ExampleRecording; 2] = [
    ExampleRecording {
        file: "lab-test-1.csv",
        scenario: "lab-test-1",
        // Table 6.2's μ = 0.0023, 30 % higher.
        truth: &[("TS_mu_s", 0.00299), ("TS_mu_c", 0.00299)],
        angle: ["theta2_rad", "theta2_dot_rad_s", "lower_motor_speed_rad_s"],
        current: "lower_motor_current_A",
        seed: 1,
    },
    ExampleRecording {
        file: "lab-test-3.csv",
        scenario: "lab-test-3",
        // Table 6.3's μ = 0.06 itself: the example starts the fit away from it.
        truth: &[],
        angle: ["theta1_rad", "theta1_dot_rad_s", "slew_motor_speed_rad_s"],
        current: "slew_motor_current_A",
        seed: 3,
    },
];

impl ExampleRecording {
    /// The truth as overrides.
    pub fn overrides(&self) -> Vec<(String, f64)> {
        self.truth.iter().map(|(n, v)| (n.to_string(), *v)).collect()
    }

    /// The recording: the scenario run with the truth, its angle quantised at its
    /// encoder's resolution and its current with the sensor's noise, every
    /// [`SAMPLE_INTERVAL`]; the CSV's text with its provenance in comments.
    pub fn recording(&self) -> Result<(SyntheticRecording, String), String> {
        let scenario = Scenario::built_in(self.scenario).ok_or_else(|| format!("no scenario {}", self.scenario))?;
        let overrides = self.overrides();
        let [angle, rate, speed] = self.angle;
        let quantum = encoder_quantum(&scenario, None, &overrides, rate, speed)?;
        let columns = [
            SensorColumn { name: angle.into(), quantum, noise: 0.0 },
            SensorColumn { name: self.current.into(), quantum: 0.0, noise: CURRENT_NOISE },
        ];
        let recording = synthetic_recording(&scenario, None, &overrides, SAMPLE_INTERVAL, &columns, self.seed)?;
        let truth: Vec<String> =
            self.truth.iter().map(|(n, v)| format!("{n} = {}", crate::naming::number(*v))).collect();
        let comments = vec![
            format!(
                "A synthetic recording of {} made by knuckle itself (`cargo run --release --example calibration`).",
                self.scenario
            ),
            format!(
                "Parameters: appendix E.1 and tables 6.2, 6.3{}.",
                if truth.is_empty() { String::new() } else { format!(", except {}", truth.join(", ")) }
            ),
            format!(
                "{angle}: quantised at {} rad, one count of the motor's 500-count encoder (table 5.19) at the joint.",
                crate::naming::number(quantum)
            ),
            format!(
                "{}: white noise of {} A standard deviation (seed {}). Sampled every {} s.",
                self.current,
                crate::naming::number(CURRENT_NOISE),
                self.seed,
                crate::naming::number(SAMPLE_INTERVAL)
            ),
        ];
        let text = recording.to_csv(&comments);
        Ok((recording, text))
    }
}
