//! Calibration (issue 33): fits parameters of the model to a recorded run by least
//! squares, as section 6.3.1 adjusted the screws' and the slewing ring's friction by
//! hand (tables 6.2, 6.3), and says how well the recording determines them.
//!
//! - [`recording`]: the recording, a CSV of time and any of the output table's columns,
//!   in their units or in others it converts.
//! - [`fit`]: the fit: the weighted residuals of the recorded columns, minimised over the
//!   chosen parameters by the `levenberg-marquardt` crate (MINPACK's algorithm) within
//!   each parameter's range, from one or more starting points; the standard errors and
//!   correlations from the Jacobian at the optimum; which parameters the recording
//!   cannot tell apart.
//! - [`synthetic`]: recordings made by knuckle itself with an encoder's quantisation and
//!   a current sensor's noise, for the examples and the tests.
//!
//! A residual is the simulated value less the recorded one at the recording's time,
//! divided by the recorded column's standard deviation (so that columns of different
//! units weigh alike) and multiplied by the column's weight (`--weights`, default 1).
//! The scenario gives the inputs; the run goes on to the recording's last time, even
//! past the scenario's `duration_s` (its solver steps as `simulate`'s do, aiming at
//! the later of the two ends, so the two give the same values), and its rows are the solver's dense output at the
//! recording's times ([`crate::sim::solver::RowGrid::at`]), so a residual does not
//! depend on where the solver stepped. A scenario's `stop_at` still ends the run (a lab
//! test ends when its stop switch trips): the state at the stop then stands for the
//! recording's later times (as the last row of `simulate`'s CSV is that state). Were the run to go on past its stop instead, the motor's
//! reversal at the trip (−7 A against +6 A recorded) would put a residual on each
//! sample between the simulated and the recorded trip, a staircase in the parameters
//! with spurious minima between its steps.

//!
//! ```no_run
//! use knuckle_core::calibration::{calibrate, CalibrationSetup, Recording};
//! use knuckle_core::scenario::Scenario;
//!
//! let recording = Recording::read("run.csv".as_ref(), false)?;
//! let setup = CalibrationSetup::new(Scenario::built_in("lab-test-1").unwrap(), &["TS_mu_s=TS_mu_c"]);
//! let fit = calibrate(&setup, &recording)?;
//! println!("{} ± {}", fit.parameters[0].value, fit.parameters[0].standard_error);
//! # Ok::<(), knuckle_core::calibration::CalibrationError>(())
//! ```

pub mod fit;
pub mod recording;
pub mod synthetic;

use std::path::PathBuf;

pub use fit::{calibrate, Calibration, CalibrationSetup, ColumnRms, FittedParameter};
pub use recording::Recording;

/// Why a calibration cannot run.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// The recording cannot be used.
    #[error("{}{}: {message}", .path.display(), if *.line > 0 { format!(":{line}") } else { String::new() })]
    Recording {
        /// The recording's file.
        path: PathBuf,
        /// Its line (0: the file as a whole).
        line: u64,
        /// Why.
        message: String,
    },
    /// A parameter to fit that cannot be fitted.
    #[error("--fit {name}: {message}")]
    Parameter {
        /// Its name.
        name: String,
        /// Why.
        message: String,
    },
    /// A weight that cannot be used.
    #[error("--weights: {0}")]
    Weight(String),
    /// The scenario does not make a model with these parameters.
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    /// The run at the starting point failed.
    #[error("the run at the starting point failed: {0}")]
    Run(String),
}
