//! The state machine: `fmi2SetupExperiment` … `fmi2Reset`.

use super::*;

/// `fmi2SetupExperiment`: the start time; a defined tolerance becomes the solver's
/// relative tolerance unless the parameter `relativeTolerance` is set.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    tolerance_defined: Fmi2Boolean,
    tolerance: f64,
    start_time: f64,
    stop_time_defined: Fmi2Boolean,
    stop_time: f64,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2SetupExperiment", |fmu| {
            if tolerance_defined != 0 {
                fmu.instance.default_tolerance(tolerance)?;
            }
            fmu.instance.setup_experiment(start_time, (stop_time_defined != 0).then_some(stop_time))
        })
    }
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2EnterInitializationMode", |fmu| fmu.instance.enter_initialization()) }
}

/// `fmi2ExitInitializationMode`: builds and validates the model (errors name the
/// parameter) and starts the simulation.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2ExitInitializationMode", |fmu| fmu.instance.exit_initialization()) }
}

/// `fmi2Terminate`.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2Terminate", |fmu| fmu.instance.terminate()) }
}

/// `fmi2Reset`: every variable back to its start value, as after instantiation.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2Reset", |fmu| fmu.instance.reset()) }
}
