//! Co-simulation: `fmi2DoStep`, `fmi2CancelStep` and the status inquiries.

use super::*;

/// `fmi2SetRealInputDerivatives`: not supported (`canInterpolateInputs="false"`).
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const c_int,
    _value: *const f64,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2SetRealInputDerivatives", |_| Err(unsupported("input interpolation"))) }
}

/// `fmi2GetRealOutputDerivatives`: not supported (`maxOutputDerivativeOrder="0"`).
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2GetRealOutputDerivatives", |_| Err(unsupported("output derivatives"))) }
}

/// `fmi2DoStep`: advances from `current` (the time reached) by `h` > 0, synchronously.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    current: f64,
    h: f64,
    _no_set_fmu_state_prior: Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2DoStep", |fmu| {
            if fmu.logging_on {
                fmu.instance.messages.push((Status::Ok, format!("fmi2DoStep from t = {current} s by {h} s")));
            }
            fmu.instance.do_step(current, h)
        })
    }
}

/// `fmi2CancelStep`: steps are synchronous, there is nothing to cancel.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2CancelStep", |_| Err(unsupported("asynchronous steps to cancel"))) }
}

/// `fmi2GetStatus`: steps are synchronous, no status is pending.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: Fmi2Component, _kind: c_int, _value: *mut Fmi2Status) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2GetStatus", |_| Ok(Status::Discard)) }
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` (2) is the time reached.
///
/// # Safety
/// `c` is a live component; `value` is writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: Fmi2Component, kind: c_int, value: *mut f64) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2GetRealStatus", |fmu| {
            if kind != 2 || value.is_null() {
                return Ok(Status::Discard);
            }
            *value = fmu.instance.time();
            Ok(Status::Ok)
        })
    }
}

/// `fmi2GetIntegerStatus`: none.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Fmi2Component, _kind: c_int, _value: *mut c_int) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2GetIntegerStatus", |_| Ok(Status::Discard)) }
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` (3) is false: the FMU never ends a
/// simulation itself.
///
/// # Safety
/// `c` is a live component; `value` is writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Fmi2Component, kind: c_int, value: *mut Fmi2Boolean) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2GetBooleanStatus", |_| {
            if kind != 3 || value.is_null() {
                return Ok(Status::Discard);
            }
            *value = 0;
            Ok(Status::Ok)
        })
    }
}

/// `fmi2GetStringStatus`: none.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(c: Fmi2Component, _kind: c_int, _value: *mut *const c_char) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2GetStringStatus", |_| Ok(Status::Discard)) }
}
